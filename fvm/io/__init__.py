"""Files out: results.h5, ParaView files, figures and the comparison report (the data root of the
inputs: fvm.spec.data)."""
