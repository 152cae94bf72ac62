"""The run's specification: what a config says, typed and validated, before any model exists.

``sections`` (the typed tables), ``keys`` (a key's metadata), ``config`` (load, parse), ``sources``
(extends, --set), ``data`` (where a named file is found), ``ranges`` (plausible inputs). Below
``fvm.site`` (which builds a model from these types) and ``fvm.app`` (which runs it); it imports
``fvm.material`` and ``fvm.core`` only (core constants own some defaults).
"""
