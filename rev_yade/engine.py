"""Config adapter: the ``rev_yade`` engine of ``fvm`` runs (entry point in pyproject).

``[material]`` keys: ``relative_density`` or ``void_ratio`` (each REV is prepared at its own
zone's initial stress and this density), ``e_min`` / ``e_max`` (the void-ratio limits that turn
``relative_density`` into e = e_max - Dr (e_max - e_min); default Toyoura's 0.6 / 1.0, see
docs/rev_yade.md for the REVs' own limits), ``workers`` (default: one per core), ``backend``
('local' or 'mpi'; with 'mpi', start the run as ``mpiexec -n N python -m fvm run ...``: rank 0
hosts, ranks above 0 serve the REVs, see ``serve_worker``), ``launcher`` ("python", "yade" or the
path of a yade executable: what starts each local worker; default $REV_YADE_LAUNCHER, else
"python"), ``timeout`` (s, per macro step), ``preset``
(``rev_yade.presets``, default 'small') and any :class:`rev_yade.RevConfig` field over the
preset (``n_particles``, ``model``, ``scale``, ``damping``, ``boundary``, ``seed``, ...).
"""
from __future__ import annotations

import dataclasses
import shutil

import numpy as np

from fvm.material.measures import E_MAX, E_MIN, initial_void_ratios
from fvm.material.schema import ConfigError, Table, validate_density

from .config import RevConfig
from .pool import DEFAULT_TIMEOUT
from .presets import ENGINE_DEFAULT, PRESETS, rev_config

POOL_KEYS = {"workers": int, "backend": str, "timeout": float, "preset": str, "launcher": str}
# one line per RevConfig field, for docs/config.md (a field without one fails the reference: test_config_doc)
FIELD_DOCS = {
    "n_particles": ("", "spheres per REV"),
    "model": ("", "1: the size curve's diameters times `scale`; 2: the curve as is"),
    "scale": ("", "model 1's size factor on the diameters"),
    "size_curve": ("", "grain size curve (rev_yade.psd)"),
    "density": ("kg/m3", "grain density"),
    "e_mod": ("Pa", "PFC effective modulus E* of the contacts"),
    "kn_ks": ("", "normal / tangential contact stiffness"),
    "mu": ("", "sliding friction coefficient"),
    "mu_r": ("", "rolling friction coefficient (PFC's)"),
    "damping": ("", "Cundall local damping inside the REV, in [0, 1)"),
    "boundary": ("", "`periodic` or `walls`"),
    "seed": ("", "random seed of the packings"),
    "e_tol": ("", "|e - e0| allowed after compaction"),
    "stress_tol": ("", "relative error on each principal stress after consolidation"),
    "dt_safety": ("", "DEM step as a fraction of YADE's P-wave time step, in (0, 1]"),
    "prep_strain_step": ("", "largest strain per DEM step while compacting"),
    "compaction": ("", "`k0` (under the zone's stress ratio) or `isotropic`"),
    "compaction_rolling": ("", "rolling friction while compacting: `scaled`, `zero`, `full` or a number"),
    "preshear": ("", "drained unload-reload shear cycles after consolidation (0: none)"),
    "compaction_floor": ("Pa", "compaction at max(p_goal, floor); 0: every packing at its own stress"),
    "prep_max_steps": ("", "DEM steps per servo stage while preparing (default 60000 (N/300)^(1/3))"),
    "cache_dir": ("", "packing cache (default $GEOMS_CACHE or ~/.cache/geomultiscale/packings)"),
}
DENSITY_KEYS = ("relative_density", "void_ratio")
LIMIT_KEYS = {"e_min": E_MIN, "e_max": E_MAX}   # Toyoura's by default, used with relative_density


class RevEngine:
    # per zone through zone_data (the REV's void ratio): layers may differ in them and share one pool;
    # keys of the REV itself (n_particles, scale, damping, boundary, ...) make a pool per layer
    zone_keys = DENSITY_KEYS + tuple(LIMIT_KEYS)

    def validate(self, table):
        t = Table(table, "material")
        validate_density(t, DENSITY_KEYS)
        t.get("workers", int, 0, lambda v: v >= 1, "must be >= 1")
        t.choice("backend", ("local", "mpi"), "local")
        t.get("timeout", float, DEFAULT_TIMEOUT, lambda v: v > 0, "must be > 0 s")
        t.choice("preset", tuple(PRESETS), ENGINE_DEFAULT)
        launcher = t.get("launcher", str, None, lambda v: v == "python" or shutil.which(v) is not None,
                         'must be "python", "yade" (on PATH) or the path of a yade executable')
        if launcher not in (None, "python") and table.get("backend", "local") != "local":
            raise ConfigError(f"[material] launcher = {launcher!r}: applies to backend \"local\" only")
        e_min = t.get("e_min", float, LIMIT_KEYS["e_min"], lambda v: v > 0, "must be > 0")
        t.get("e_max", float, LIMIT_KEYS["e_max"], lambda v: v > e_min, f"must be > e_min = {e_min}")
        if "void_ratio" in table and set(LIMIT_KEYS) & set(table):
            raise ConfigError("[material] e_min / e_max apply to relative_density only, not to void_ratio")
        fields = {f.name for f in dataclasses.fields(RevConfig)}
        known = fields | set(POOL_KEYS) | set(DENSITY_KEYS) | set(LIMIT_KEYS)
        for key in set(table) - known:
            raise ConfigError(f"[material] unknown key {key!r} for rev_yade (known: {', '.join(sorted(known))})")
        t.allow(*(set(table) & fields))
        t.finish()
        try:
            self._rev_config(table)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"[material] {exc}") from None

    @staticmethod
    def _rev_config(table) -> RevConfig:
        fields = {f.name for f in dataclasses.fields(RevConfig)}
        return rev_config(table.get("preset", ENGINE_DEFAULT), **{k: v for k, v in table.items() if k in fields})

    def build(self, table, n_zones):
        from .pool import Pool

        return Pool(self._rev_config(table), n_workers=table.get("workers"), backend=table.get("backend", "local"),
                    timeout=table.get("timeout", DEFAULT_TIMEOUT), launcher=table.get("launcher"))

    def zone_data(self, table, n_zones):
        return {"void_ratio": np.full(n_zones, initial_void_ratio(table))}

    def reference(self):
        """The [material] keys (docs/config.md): the density, the pool's keys, every RevConfig field
        with its default under the engine's default preset."""
        small = rev_config(ENGINE_DEFAULT)
        rows = [dict(key="relative_density", kind="number", default="one of them required", range="[0, 1]",
                     doc="initial Dr: e0 = e_max - Dr (e_max - e_min)"),
                dict(key="void_ratio", kind="number", default="one of them required", range="> 0",
                     doc="initial void ratio e0 of every REV; excludes relative_density, e_min, e_max"),
                dict(key="e_min", kind="number", default=repr(E_MIN), range="> 0", doc="with relative_density"),
                dict(key="e_max", kind="number", default=repr(E_MAX), range="> e_min", doc="with relative_density"),
                dict(key="workers", kind="integer", default="one per core", range=">= 1", doc="worker processes"),
                dict(key="backend", kind="string", default='"local"', range="local, mpi",
                     doc="`mpi`: start as `mpiexec -n N python -m fvm run ...` (docs/cluster.md)"),
                dict(key="timeout", kind="number", unit="s", default=repr(DEFAULT_TIMEOUT), range="> 0",
                     doc="a worker's answer to one request"),
                dict(key="preset", kind="string", default=f'"{ENGINE_DEFAULT}"', range=", ".join(PRESETS),
                     doc="named REV size (rev_yade.presets); keys given beside it win"),
                dict(key="launcher", kind="string", default="python ($REV_YADE_LAUNCHER if set)",
                     range='"yade" or a path to a yade executable', doc="workers started as `yade -n -x` "
                     "(local backend; docs/microstructure.md)")]
        for f in dataclasses.fields(RevConfig):
            unit, doc = FIELD_DOCS[f.name]
            rows.append(dict(key=f.name, kind=f.type if isinstance(f.type, str) else f.type.__name__, unit=unit,
                             default=repr(getattr(small, f.name)), range="checked by RevConfig", doc=doc))
        return rows

    def caveats(self, table):
        """For summary.html: this REV's size and grains against the paper's REV (the ``paper`` preset)."""
        cfg, paper = self._rev_config(table), rev_config("paper")
        grains = (f"the Toyoura curve x {cfg.scale:g} (model 1, d50 {cfg.d50 * 1e3:.3g} mm)" if cfg.model == 1
                  else f"the Toyoura curve as is (d50 {cfg.d50 * 1e3:.3g} mm)")
        out = [f"DEM REVs of {cfg.n_particles} spheres of {grains}, {cfg.boundary} boundary, local damping "
               f"{cfg.damping:g}; the paper's REV has {paper.n_particles} spheres of the Toyoura curve as is "
               f"(d50 {paper.d50 * 1e3:.3g} mm) between rigid walls (docs/rev_yade.md)"]
        if cfg.n_particles < paper.n_particles:
            out.append(f"a {cfg.n_particles}-sphere REV is a demonstration of the coupling, not a converged REV: its "
                       "stress is granular (a few contacts carry it), its response differs from seed to seed "
                       "(docs/rev_yade.md, docs/reproducibility.md)")
        return out

    def cost_model(self, table, n_zones, cores):
        """The run's cost on ``cores`` cores (`fvm.material.registry.CostEstimate`; `rev_yade.cost`)."""
        from .cost import RevCost
        return RevCost(self._rev_config(table), table.get("backend", "local"), table.get("workers"), cores)

    def conformance_cases(self):
        """The test REV's cases (`rev_yade.testing.conformance_cases`)."""
        from .testing import conformance_cases
        return conformance_cases()

    def serve_worker(self, table) -> bool:
        """With ``backend = "mpi"`` on a rank above 0: serve rank 0's pool until it closes (True);
        else False (rank 0, or another backend)."""
        if table.get("backend", "local") != "mpi":
            return False
        from .workers.transports import mpi
        if mpi.rank() == 0:
            return False
        mpi.serve_main()
        return True


def initial_void_ratio(table) -> float:
    """The REVs' void ratio from a [material] table: void_ratio, or e_max - Dr (e_max - e_min)."""
    lim = {k: float(table.get(k, v)) for k, v in LIMIT_KEYS.items()}
    return float(initial_void_ratios(1, table.get("relative_density"), table.get("void_ratio"), **lim,
                                     who="[material]")[0])
