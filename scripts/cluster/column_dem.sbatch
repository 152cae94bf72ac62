#!/bin/bash
# The paper's DEM column on a Slurm cluster (docs/cluster.md). Submit from the repository root:
#     sbatch scripts/cluster/column_dem.sbatch configs/column_dem_dr25.toml $SCRATCH/runs/dr25
# A job that reaches its wall-time limit writes a safety checkpoint and submits its continuation.
# Predicted wall time (docs/cluster.md, "Cost law and estimate"; python -m fvm estimate CONFIG
# --cores 11 --set 'material.backend="mpi"'): about 850 h of shaking plus 1.7 h of packing
# preparation for either density, i.e. about 18 jobs of 48 h; the
# paper's figure is 6 h on 8 cores. Check a config with the same command before submitting.
#SBATCH --job-name=dem-column
#SBATCH --ntasks=11                 # rank 0 hosts the column, ranks 1-10 one REV each (10 zones)
#SBATCH --cpus-per-task=1
#SBATCH --mem-per-cpu=1G            # a worker rank: 345 MB measured (300 spheres), ~410 MB estimated (7000)
#SBATCH --time=48:00:00
#SBATCH --signal=B:USR1@900         # 15 min before the limit, to this script, which passes it on
#SBATCH --output=%x-%j.log
set -u
CONFIG=${1:?usage: sbatch column_dem.sbatch CONFIG OUT}
OUT=${2:?usage: sbatch column_dem.sbatch CONFIG OUT}
PYTHON=${PYTHON:-.venv/bin/python}
SELF=${SLURM_SUBMIT_DIR:-$PWD}/scripts/cluster/column_dem.sbatch   # submitted from the repository root
export OMP_NUM_THREADS=1
export GEOMS_CACHE=${GEOMS_CACHE:-$HOME/.cache/geomultiscale/packings}   # shared by every rank and job
export HDF5_USE_FILE_LOCKING=FALSE  # results.h5 on a network file system

if [ -f "$OUT/checkpoint.npz" ] || [ -f "$OUT/checkpoint.pkl" ]; then   # .pkl: an older version's, which resume refuses
    ARGS=(resume "$OUT")
else
    ARGS=(run "$CONFIG" --out "$OUT" --set 'material.backend="mpi"')
fi
# the ranks' allocator, as the local workers' (jemalloc unless $REV_YADE_MALLOC says otherwise; rev_yade.dem.yadeenv)
PRELOAD=$("$PYTHON" -c 'from rev_yade.dem import yadeenv; print(yadeenv.malloc_preload().get("LD_PRELOAD", ""))')
LD_PRELOAD=$PRELOAD mpiexec -x LD_PRELOAD -n "${SLURM_NTASKS:-11}" "$PYTHON" -m fvm "${ARGS[@]}" &
MPI=$!
trap 'kill -USR1 $MPI' USR1         # mpiexec passes SIGUSR1 to every rank; rank 0 checkpoints
wait $MPI
CODE=$?
while kill -0 $MPI 2>/dev/null; do  # wait returned for the trap: wait for the ranks to finish
    wait $MPI
    CODE=$?
done
case $CODE in
    0) echo "done: $OUT" ;;
    4) echo "stopped before the time limit (safety checkpoint): continuing in a new job"
       sbatch "$SELF" "$CONFIG" "$OUT" ;;
    *) echo "failed with exit code $CODE; after a fix, sbatch $SELF $CONFIG $OUT continues from $OUT/checkpoint.npz"
       exit "$CODE" ;;
esac
