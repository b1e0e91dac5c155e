"""Property tests of the readers: random corruptions of valid small files in every format
(truncation, byte flips, inserted and deleted bytes, header digits changed) never crash, never
hang, never load with fewer faces than the header declares, and are refused with one line
that starts with the file's name and passes on no numpy or operating-system wording. The
seed files are the fuzz corpus of ``bench/fuzz_readers.py``; the inputs that fuzzer found
crashing are tests below.
"""

from __future__ import annotations

import signal
import sys
import warnings
from pathlib import Path

import pytest

import curvhist

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

BENCH = Path(__file__).resolve().parents[1] / "bench"
sys.path.insert(0, str(BENCH))
from fuzz_readers import CORPUS, declared_counts, lost_data  # noqa: E402

SEEDS = sorted(p for p in CORPUS.iterdir() if not p.name.startswith("crash-"))
HANG_SECONDS = 5


def _on_alarm(signum, frame):
    raise TimeoutError(f"a reader took more than {HANG_SECONDS} s")


def load_or_mesh_error(path: Path):
    """curvhist.load's result, or None when it raised MeshError; anything else propagates,
    and so does a hang (SIGALRM)."""
    previous = signal.signal(signal.SIGALRM, _on_alarm)
    signal.alarm(HANG_SECONDS)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            raw = curvhist.io.read_mesh_file(path)
            curvhist.load(path)
        return raw
    except curvhist.MeshError as error:
        assert_plain_message(str(error), path)
        return None
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


#: Wording of numpy, Python or the operating system that a message must not pass on.
LEAKED_WORDS = (
    "unmatched data",
    "cannot reshape",
    "allow_pickle",
    "errno",
    "out of bounds",
    "could not convert",
    "invalid literal",
    "traceback",
    "numpy",
    "dtype",
)


def assert_plain_message(message: str, path: Path) -> None:
    """One line, starting with the file's name, in the user's terms."""
    assert "\n" not in message, message
    assert message.startswith(f"{path.name}: "), message
    leaked = [word for word in LEAKED_WORDS if word in message.lower()]
    assert not leaked, f"{message!r} says {leaked}"


@st.composite
def corruptions(draw, data: bytes) -> bytes:
    kind = draw(st.sampled_from(["truncate", "flip", "insert", "delete", "digit"]))
    data = bytearray(data)
    if kind == "truncate":
        return bytes(data[: draw(st.integers(0, len(data)))])
    if kind == "flip":
        for _ in range(draw(st.integers(1, 4))):
            data[draw(st.integers(0, len(data) - 1))] = draw(st.integers(0, 255))
    elif kind == "insert":
        at = draw(st.integers(0, len(data)))
        data[at:at] = draw(st.binary(min_size=1, max_size=8))
    elif kind == "delete":
        at = draw(st.integers(0, len(data) - 1))
        del data[at : at + draw(st.integers(1, 16))]
    else:
        digits = [i for i, byte in enumerate(data[:400]) if 48 <= byte <= 57]
        if digits:
            data[draw(st.sampled_from(digits))] = draw(st.integers(48, 57))
    return bytes(data)


@pytest.mark.parametrize("seed", SEEDS, ids=lambda p: p.name)
def test_corrupted_files_load_fully_or_raise_mesh_error(seed, tmp_path_factory):
    folder = tmp_path_factory.mktemp("corrupt")
    original = seed.read_bytes()

    @settings(
        max_examples=60,
        deadline=None,
        database=None,
        suppress_health_check=[HealthCheck.function_scoped_fixture],
    )
    @given(corruptions(original))
    def check(data):
        path = folder / seed.name
        path.write_bytes(data)
        raw = load_or_mesh_error(path)
        if raw is not None:
            assert lost_data(seed.name, data, raw) is None

    check()


def test_seed_files_load_whole():
    for seed in SEEDS:
        raw = load_or_mesh_error(seed)
        assert raw is not None, seed.name
        vertices, faces = declared_counts(seed.name, seed.read_bytes())
        assert vertices is None or len(raw.vertices) == vertices
        assert faces is None or len(raw.faces) == faces


# ---- inputs the fuzzer found crashing (bench/fuzz_readers.py, random engine, seed 0) -----------


def test_obj_without_faces_is_a_mesh_error_not_an_index_error(tmp_path):
    path = tmp_path / "vertices_only.obj"
    path.write_bytes(b"v 0 0 0\nv 1 0 0\nv 0 1 0\n")
    with pytest.raises(curvhist.MeshError, match="no faces"):
        curvhist.load(path)


def test_comment_on_the_last_line_without_newline(tmp_path):
    path = tmp_path / "comment.obj"
    path.write_bytes(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\n# https://gi")
    raw = curvhist.io.read_mesh_file(path)
    assert raw.faces.tolist() == [[0, 1, 2], [0, 1, 3]]
    only_comment = tmp_path / "only_comment.obj"
    only_comment.write_bytes(b"# nothing else")
    with pytest.raises(curvhist.MeshError):
        curvhist.load(only_comment)


# ---- face arrays given to Mesh -----------------------------------------------------------------


@settings(max_examples=50, deadline=None, database=None)
@given(
    st.lists(st.tuples(*[st.integers(0, 3)] * 3), min_size=1, max_size=6),
    st.floats(0.01, 0.99),
)
def test_mesh_refuses_fractional_indices_and_keeps_whole_ones(rows, fraction):
    import numpy as np

    vertices = np.eye(4, 3)
    faces = np.array(rows, dtype=float)
    mesh = curvhist.Mesh(vertices, faces)
    assert np.array_equal(mesh.faces, np.array(rows))
    faces[0, 0] += fraction
    with pytest.raises(curvhist.MeshError, match="whole numbers"):
        curvhist.Mesh(vertices, faces)
