"""The studies' resumable result files: one JSON row per finished job in ``rows.jsonl``, appended as
each job ends, so that a stopped study resumes where it was (jobs whose row is there are skipped)."""
from __future__ import annotations

import json
import pathlib
from concurrent.futures import ProcessPoolExecutor


def read(path) -> list[dict]:
    path = pathlib.Path(path)
    return [json.loads(x) for x in path.read_text().splitlines()] if path.exists() else []


def append(path, row: dict) -> None:
    pathlib.Path(path).parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a") as f:
        f.write(json.dumps(row) + "\n")


def run(path, job, todo: list[tuple], jobs: int = 1, say=None) -> None:
    """``job(*args)`` for each tuple of ``todo`` on ``jobs`` processes; each row appended to ``path``
    as it comes, then ``say(row)`` printed."""
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        for row in pool.map(job, *zip(*todo)) if todo else ():
            append(path, row)
            if say:
                print(say(row), flush=True)
