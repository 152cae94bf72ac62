"""The data root: where ground-motion records, reference outputs and other input files live.

Default: the repository's ``data/`` folder (records and references shipped with it, provenance and
licences in ``data/PROVENANCE.md``); the environment variable ``GEOMS_DATA`` overrides it, as
``GEOMS_CACHE`` does for the packing cache.

A file named in a config (``[motion] file``, ``[mesh] file``) is found by :func:`resolve`:
an absolute path is taken as it is; a path starting with ``./`` or ``../`` is relative to the
config file's folder; any other relative path is relative to the data root
(``file = "ground_motions/RSN765_LOMAP_G01090.AT2"``).
"""
from __future__ import annotations

import os
from pathlib import Path

REPOSITORY_DATA = Path(__file__).resolve().parents[2] / "data"


def root() -> Path:
    """The data root: ``$GEOMS_DATA`` if set, else the repository's ``data/``."""
    env = os.environ.get("GEOMS_DATA")
    return Path(env).expanduser() if env else REPOSITORY_DATA


def resolve(name: str, config_dir: Path | str = ".") -> Path:
    """Absolute path of a file named in a config (see the module docstring); not checked."""
    path = Path(name).expanduser()
    if path.is_absolute():
        return path
    if name.startswith(("./", "../")):
        return (Path(config_dir) / path).resolve()
    return (root() / path).resolve()


def path(*parts: str) -> Path:
    """A file under the data root, e.g. ``path("ground_motions", "NIS090.AT2")``."""
    return root().joinpath(*parts)
