"""A REV worker run by a ``yade`` executable (``[material] launcher = "yade"``, or a path to one):
``yade -n -x rev_yade/workers/yade_worker.py local`` serves the host over ``local``'s pipes, with the
YADE (and Python) of that executable; ``rev_yade`` is found through PYTHONPATH, set by the host."""
import sys

if __name__ == "__main__":   # yade runs a script in its own __main__ namespace
    from rev_yade.workers.transports import backend

    backend(sys.argv[1] if len(sys.argv) > 1 else "local").serve_main()
