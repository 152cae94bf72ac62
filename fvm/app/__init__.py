"""The application: the run (with checkpoints and progress), the estimate, the Python API, the
config reference and the command line; the config itself is fvm.spec."""
