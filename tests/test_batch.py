"""The batch's pieces without a cluster: inputs, rows, control limits, the folder watch, the
summary files."""

from __future__ import annotations

import csv
import json
import os

import pytest

from batch_support import write_parts
from curvhist.batching import individuals_limits, process_part, read_summary, write_summary
from curvhist.batching.charts import D2_PAIRS, key_features, specification_limits
from curvhist.batching.engine import FolderWatch, hashed
from curvhist.batching.inputs import content_hash, expand_inputs, part_folder_name
from curvhist.batching.part import COLUMNS, finished_row
from support import run_cli


def test_individuals_limits_from_the_moving_range():
    values = [1.0, 1.1, 0.9, 1.0, 1.05, 0.95, 1.0, 5.0]
    limits = individuals_limits(values)
    mean = sum(values) / len(values)
    moving = [abs(b - a) for a, b in zip(values, values[1:])]
    sigma = sum(moving) / len(moving) / D2_PAIRS
    assert limits["mean"] == pytest.approx(mean)
    assert limits["sigma"] == pytest.approx(sigma)
    assert limits["ucl"] == pytest.approx(mean + 3 * sigma)
    assert limits["out_of_control"] == [7]
    # missing values are skipped but indices stay those of the parts
    assert individuals_limits([None, *values])["out_of_control"] == [8]
    assert individuals_limits([1.0, None]) is None


def test_expand_inputs_files_folders_patterns(tmp_path):
    paths = write_parts(tmp_path / "a", 3)
    (tmp_path / "a" / "notes.txt").write_text("x")
    (tmp_path / "a" / ".hidden.ply").write_text("x")
    found = expand_inputs([tmp_path / "a", str(tmp_path / "a" / "part0*.ply"), paths[0]])
    assert found == [p.resolve() for p in paths]  # each once, in order, no text or hidden file
    with pytest.raises(ValueError, match="no mesh file matches"):
        expand_inputs([str(tmp_path / "nothing*.stl")])


def test_hashed_in_order_with_the_error_of_a_missing_file(tmp_path):
    paths = write_parts(tmp_path, 5)
    gone = tmp_path / "gone.ply"
    result = list(hashed([*paths[:3], gone, *paths[3:]]))
    assert [path for path, _ in result] == [*paths[:3], gone, *paths[3:]]
    digests = [digest for _, digest in result]
    assert isinstance(digests[3], FileNotFoundError)
    assert digests[:3] + digests[4:] == [content_hash(p) for p in paths]


def test_folder_watch_takes_files_once_stable(tmp_path):
    watch = FolderWatch(tmp_path)
    part = tmp_path / "scan.ply"
    part.write_bytes(b"ply\n")
    assert watch.poll() == []  # seen once: may still be growing
    with open(part, "ab") as handle:
        handle.write(b"more")
    assert watch.poll() == []  # changed since: still not complete
    (tmp_path / ".scan2.ply.part").write_bytes(b"x")
    assert watch.poll() == [part.resolve()]
    assert watch.poll() == []  # taken once


def test_process_part_rows_ok_and_failed_and_resumable(tmp_path):
    good, broken = write_parts(tmp_path / "in", 1, corrupt=True)
    digest = content_hash(good)
    folder = tmp_path / "out" / "parts" / part_folder_name(good, digest)
    row = process_part(str(good), digest, str(folder), {"rings": 1, "html": False})
    assert row["status"] == "ok" and row["error"] == ""
    assert row["faces"] == 1280 and row["regions"] >= 1  # icosphere level 3: 20 * 4**3 faces
    assert (
        sum(row[f"n_{kind}"] for kind in ("plane", "sphere", "cylinder", "cone", "torus", "other"))
        <= row["regions"]
    )
    assert (folder / "report.json").is_file() and (folder / "row.json").is_file()
    assert [p.name for p in folder.parent.iterdir()] == [folder.name]  # no temporary left
    assert finished_row(folder, str(good), digest)["source"] == "resumed"
    assert finished_row(folder, str(good), "0" * 64) is None  # other content: not finished

    bad_digest = content_hash(broken)
    bad_folder = tmp_path / "out" / "parts" / part_folder_name(broken, bad_digest)
    bad = process_part(str(broken), bad_digest, str(bad_folder), {})
    assert bad["status"] == "failed" and bad["error"] and "\n" not in bad["error"]
    assert not bad_folder.exists()
    assert sorted(os.listdir(folder.parent)) == [folder.name]


def test_summary_files_round_trip(tmp_path):
    rows = [
        {
            **dict.fromkeys(COLUMNS),
            "file": f"p{i}.ply",
            "status": "ok",
            "regions": 3 + (i == 5),
            "noise_sigma": 0.01 * (1 + (i == 5) * 20),
            "faces": 100,
        }
        for i in range(8)
    ]
    rows.append({**dict.fromkeys(COLUMNS), "file": "bad.ply", "status": "failed", "error": "x"})
    paths = write_summary(rows, tmp_path)
    assert read_summary(tmp_path) == rows
    with open(paths["csv"]) as handle:
        assert [r["file"] for r in csv.DictReader(handle)] == [r["file"] for r in rows]
    page = paths["html"].read_text()
    assert page.count("<svg") == 2 and "9 parts, 8 ok, 1 failed" in page
    assert 'class="ok ooc"' in page  # part 5's noise sigma is out of control


def _point(fid, measured, nominal, tolerance, failed=False):
    return {
        "id": fid,
        "kind": fid.split(":")[0],
        "unit": "mm",
        "nominal": nominal,
        "measured": measured,
        "deviation": measured - nominal,
        "U": 0.01,
        "tolerance": tolerance,
        "decision": "fail" if failed else "pass",
        "out_of_tolerance": failed,
    }


def _inspected_rows():
    """Eight inspected parts: a size always present, failed by part 6; a flatness close to its
    zone; a distance present in two parts only; a failed part without features."""
    rows = []
    for i in range(8):
        points = [
            _point("diameter:N1", 10.0 + (0.5 if i == 6 else 0.01 * i), 10.0, 0.2, i == 6),
            _point("flatness:N2", 0.05 + 0.001 * i, 0.0, 0.1),
        ]
        if i < 2:
            points.append(_point("distance:N3-N1", 20.0, 20.0, 0.3))
        verdict = "fail" if i == 6 else "pass"
        rows.append(
            {
                **dict.fromkeys(COLUMNS),
                "file": f"p{i}.ply",
                "status": "ok",
                "regions": 3,
                "noise_sigma": 0.01,
                "inspection_verdict": verdict,
                "n_out_of_tolerance": int(i == 6),
                "features": points,
            }
        )
    rows.append({**dict.fromkeys(COLUMNS), "file": "bad.ply", "status": "failed", "error": "x"})
    return rows


def test_key_features_common_named_first_then_failed_then_closest():
    rows = _inspected_rows()
    assert key_features(rows) == ["diameter:N1", "flatness:N2"]  # distance: 2 of 8 parts
    assert key_features(rows, {"flatness:N2"}) == ["flatness:N2", "diameter:N1"]
    size, zone = rows[0]["features"][:2]
    assert specification_limits(size) == pytest.approx((9.8, 10.2))
    assert specification_limits(zone) == (0.1,)  # a zone: one upper limit


def test_inspection_summary_features_table_and_charts(tmp_path):
    import pyarrow.parquet as pq

    rows = _inspected_rows()
    paths = write_summary(rows, tmp_path)
    assert read_summary(tmp_path) == [{k: row.get(k) for k in COLUMNS} for row in rows]
    points = pq.read_table(paths["features_parquet"]).to_pylist()
    assert len(points) == 8 * 2 + 2  # the failed part has none
    assert [p["position"] for p in points if p["out_of_tolerance"]] == [6]
    with open(paths["features_csv"]) as handle:
        assert len(list(csv.DictReader(handle))) == len(points)
    page = paths["html"].read_text()
    assert page.count("<svg") == 4  # noise sigma, region count, the two key features
    assert "diameter:N1: out of tolerance: #6; out of control: #6" in page
    assert "flatness:N2: out of tolerance: none;" in page
    assert 'class="ok nogo"' in page  # part 6's row


def test_resume_takes_a_part_only_for_the_same_inspection(tmp_path):
    folder = tmp_path / "part"
    folder.mkdir()
    row = {**dict.fromkeys(COLUMNS), "content_hash": "ab", "status": "ok", "inspection_key": "k1"}
    (folder / "row.json").write_text(json.dumps(row))
    assert finished_row(folder, "p.ply", "ab", "k1")["source"] == "resumed"
    assert finished_row(folder, "p.ply", "ab", "k2") is None  # other nominal or tolerances
    assert finished_row(folder, "p.ply", "ab") is None  # analysed alone: not inspected


def test_cli_bad_inspection_options_are_one_line_exit_2(tmp_path):
    (part,) = write_parts(tmp_path / "in", 1)
    out = str(tmp_path / "o")
    alone = run_cli("batch", str(part), "-o", out, "--tolerances", str(tmp_path / "t.toml"))
    assert alone.returncode == 2 and "--tolerances needs --nominal" in alone.stderr
    missing = run_cli("batch", str(part), "-o", out, "--nominal", str(tmp_path / "none.ply"))
    assert missing.returncode == 2 and "nominal not found" in missing.stderr
    bad = tmp_path / "bad.toml"
    bad.write_text("[kinds\n")
    broken = run_cli(
        "batch", str(part), "-o", out, "--nominal", str(part), "--tolerances", str(bad)
    )
    assert broken.returncode == 2 and broken.stderr.count("\n") == 1
    assert not (tmp_path / "o").exists()  # nothing written on bad input


def test_cli_bad_batch_options_are_one_line_exit_2(tmp_path):
    nothing = run_cli("batch", "-o", str(tmp_path / "out"))
    assert nothing.returncode == 2 and nothing.stderr.count("\n") == 1
    assert "no input" in nothing.stderr
    both = run_cli(
        "batch",
        str(tmp_path),
        "-o",
        str(tmp_path / "o"),
        "--workers",
        "2",
        "--scheduler",
        "tcp://127.0.0.1:1",
    )
    assert both.returncode == 2 and "--scheduler" in both.stderr
    missing = run_cli("batch", str(tmp_path / "none*.ply"), "-o", str(tmp_path / "o"))
    assert missing.returncode == 2 and "no mesh file matches" in missing.stderr
    assert not (tmp_path / "o").exists()  # nothing written on bad input
