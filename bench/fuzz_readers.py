"""Bounded fuzz run of every mesh reader: mutated files must load or raise MeshError, never
crash, hang or load with fewer faces than their header declares.

The seed corpus in ``bench/fuzz_corpus/`` holds one small valid file per format and variant
(``--write-corpus`` regenerates it); inputs that crashed a reader are kept there as
``crash-*`` files and each became a test in ``tests/test_io_properties.py``. With atheris
installed (``pip install atheris``) the run is coverage-guided; otherwise random mutations
(truncation, byte flips, inserted and deleted bytes, header digits changed) are drawn with a
fixed seed. Each input runs under a 5 s alarm: a timeout counts as a hang.

Run (JSON summary to stdout)::

    .venv/bin/python bench/fuzz_readers.py --seconds 60
    .venv/bin/python bench/fuzz_readers.py --engine random --seconds 60 --seed 1
"""

from __future__ import annotations

import argparse
import hashlib
import json
import random
import signal
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

CORPUS = Path(__file__).resolve().parent / "fuzz_corpus"
HANG_SECONDS = 5


def write_corpus(folder: Path = CORPUS) -> list[Path]:
    """One small valid file per format and variant (a 12-vertex icosahedron)."""
    import trimesh

    from curvhist.io import write_ply

    folder.mkdir(parents=True, exist_ok=True)
    shape = trimesh.creation.icosphere(subdivisions=0, radius=1.0)
    vertices, faces = np.asarray(shape.vertices), np.asarray(shape.faces)
    tri = trimesh.Trimesh(vertices, faces, process=False)
    files = {
        "binary.ply": None,
        "ascii.ply": tri.export(file_type="ply", encoding="ascii"),
        "binary.stl": tri.export(file_type="stl"),
        "ascii.stl": tri.export(file_type="stl_ascii"),
        "mesh.obj": tri.export(file_type="obj"),
        "mesh.off": tri.export(file_type="off"),
        "quads.obj": "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nvt 0 0\n"
        "f 1/1 2/1 3/1 4/1\nf 1//1 2//1 5//1\nf -1 -2 -4\n",
    }
    written = []
    for name, content in files.items():
        path = folder / name
        if content is None:
            labels = np.arange(len(faces), dtype=np.int32) % 3
            write_ply(path, vertices, faces, face_properties={"segment": labels})
        else:
            path.write_bytes(content.encode() if isinstance(content, str) else content)
        written.append(path)
    return written


def declared_counts(name: str, data: bytes) -> tuple[int | None, int | None]:
    """(vertices, faces) the file's own header declares, read independently of curvhist;
    None where the format states no count."""
    import re

    suffix = Path(name).suffix.lower()
    if suffix == ".ply":
        header = data[: data.find(b"end_header") + 1]
        vertices = re.search(rb"element vertex (\d+)", header)
        faces = re.search(rb"element face (\d+)", header)
        return tuple(int(m.group(1)) if m else None for m in (vertices, faces))
    if suffix == ".off":
        words = re.sub(rb"#[^\n]*", b" ", data).split()
        if len(words) >= 3 and words[0] == b"OFF" and words[1].isdigit() and words[2].isdigit():
            return int(words[1]), int(words[2])
    if suffix == ".stl" and not data.lstrip().startswith(b"solid") and len(data) >= 84:
        return None, int.from_bytes(data[80:84], "little")
    return None, None


def declared_face_count(name: str, data: bytes) -> int | None:
    return declared_counts(name, data)[1]


def lost_data(name: str, data: bytes, raw) -> str | None:
    """What a successful read lost against the header's counts, or None."""
    vertices, faces = declared_counts(name, data)
    if vertices is not None and len(raw.vertices) != vertices:
        return f"header declares {vertices} vertices, {len(raw.vertices)} loaded"
    if faces is not None and len(raw.faces) < faces:  # polygons may give more triangles
        return f"header declares {faces} faces, {len(raw.faces)} triangles loaded"
    return None


def check_one(name: str, data: bytes, folder: Path) -> str | None:
    """None when the reader behaved; otherwise a description of the failure."""
    import curvhist

    path = folder / name
    path.write_bytes(data)
    signal.alarm(HANG_SECONDS)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            raw = curvhist.io.read_mesh_file(path)
            curvhist.load(path)
    except curvhist.MeshError:
        return None
    except TimeoutError:
        return f"hang (more than {HANG_SECONDS} s)"
    except Exception as error:  # noqa: BLE001 - any other exception is the finding
        return f"crash: {type(error).__name__}: {error}"
    finally:
        signal.alarm(0)
    lost = lost_data(name, data, raw)
    return f"silent loss: {lost}" if lost else None


def mutate(data: bytes, rng: random.Random) -> bytes:
    """One random corruption: truncation, byte flips, an inserted or deleted run, or a header
    digit changed."""
    data = bytearray(data)
    kind = rng.choice(["truncate", "flip", "insert", "delete", "digit"])
    if kind == "truncate":
        return bytes(data[: rng.randrange(len(data) + 1)])
    if kind == "flip":
        for _ in range(rng.randint(1, 4)):
            data[rng.randrange(len(data))] = rng.randrange(256)
    elif kind == "insert":
        at = rng.randrange(len(data) + 1)
        data[at:at] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 8)))
    elif kind == "delete":
        at = rng.randrange(len(data))
        del data[at : at + rng.randint(1, 16)]
    else:
        digits = [i for i, byte in enumerate(data[:400]) if 48 <= byte <= 57]
        if digits:
            data[rng.choice(digits)] = rng.randrange(48, 58)
    return bytes(data)


def _on_alarm(signum, frame):
    raise TimeoutError


def run_random(seeds: list[Path], seconds: float, seed: int, folder: Path) -> dict:
    rng = random.Random(seed)
    counts = {"inputs": 0, "findings": []}
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        source = rng.choice(seeds)
        data = mutate(source.read_bytes(), rng)
        counts["inputs"] += 1
        finding = check_one(source.name, data, folder)
        if finding:
            counts["findings"].append(_keep_crash(source.name, data, finding))
    return counts


def run_atheris(seeds: list[Path], seconds: float, folder: Path) -> dict:
    """libFuzzer ends the process when its time is up, so it runs in a child process that
    keeps its counts in a status file."""
    import subprocess

    status = folder / "status.json"
    command = [sys.executable, __file__, "--atheris-child", str(status), "--seconds", str(seconds)]
    subprocess.run(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False)
    if not status.exists():
        return {"inputs": 0, "findings": [], "error": "the atheris run wrote no status"}
    return json.loads(status.read_text())


def atheris_child(seeds: list[Path], seconds: float, status: Path) -> None:
    import atheris

    names = [seed.name for seed in seeds]
    counts = {"inputs": 0, "findings": []}
    folder = status.parent

    def one_input(payload: bytes):
        if not payload:
            return
        counts["inputs"] += 1
        name = names[payload[0] % len(names)]
        finding = check_one(name, payload[1:], folder)
        if finding:
            counts["findings"].append(_keep_crash(name, payload[1:], finding))
        if finding or counts["inputs"] % 100 == 0:
            status.write_text(json.dumps(counts))

    with tempfile.TemporaryDirectory() as work_corpus:
        for index, seed in enumerate(seeds):  # the format is chosen by the first byte
            Path(work_corpus, seed.name).write_bytes(bytes([index]) + seed.read_bytes())
        argv = [sys.argv[0], f"-max_total_time={int(seconds)}", "-max_len=8192", work_corpus]
        atheris.Setup(argv, one_input)
        with atheris.instrument_imports():
            import curvhist.io  # noqa: F401 - instrumented for coverage
            import curvhist.text_formats  # noqa: F401
        status.write_text(json.dumps(counts))
        atheris.Fuzz()


def _keep_crash(name: str, data: bytes, finding: str) -> dict:
    digest = hashlib.sha1(data).hexdigest()[:12]
    path = CORPUS / f"crash-{digest}{Path(name).suffix}"
    path.write_bytes(data)
    return {"file": path.name, "format": name, "finding": finding.splitlines()[0][:200]}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--engine", choices=["auto", "atheris", "random"], default="auto")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--write-corpus", action="store_true", help="regenerate the seed files")
    parser.add_argument("--atheris-child", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    seeds = (
        write_corpus()
        if args.write_corpus
        else sorted(p for p in CORPUS.iterdir() if not p.name.startswith("crash-"))
    )
    engine = args.engine
    if engine == "auto":
        try:
            import atheris  # noqa: F401

            engine = "atheris"
        except ImportError:
            engine = "random"
    signal.signal(signal.SIGALRM, _on_alarm)
    if args.atheris_child:
        atheris_child(seeds, args.seconds, args.atheris_child)
        return 0
    start = time.monotonic()
    with tempfile.TemporaryDirectory() as folder:
        if engine == "atheris":
            counts = run_atheris(seeds, args.seconds, Path(folder))
        else:
            counts = run_random(seeds, args.seconds, args.seed, Path(folder))
    summary = {
        "engine": engine,
        "seconds": round(time.monotonic() - start, 1),
        "seed_files": [seed.name for seed in seeds],
        **counts,
    }
    print(json.dumps(summary, indent=2))
    return 1 if counts["findings"] else 0


if __name__ == "__main__":
    sys.exit(main())
