"""A run's files: results.h5 (written and read back), ParaView files, figures, the comparison report,
digests (the data root of the inputs: fvm.spec.data)."""
