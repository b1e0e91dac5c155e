"""Leave-one-part-out choice of segmentation settings, scored against ground truth.

Parts: the shared synthetic development set (``../shared/data/synthetic``, 4 parts) and the
generated parts (``data/generated/parts``, built by ``bench/parts``). Given named candidate
settings (name -> keyword arguments of :func:`curvhist.segment`, or name -> a callable
``mesh -> labels``), for every part p and noise level the setting with the best mean
criterion on all the *other* parts at that level is chosen, and p is scored with it. The
criterion is the mean of F1@0.5 and the one-primitive share (both from
:func:`curvhist.evaluate.score_segmentation`); ties go to the earlier setting.

Prints JSON (per part and level: chosen setting and scores; per level: leave-one-part-out
means, the in-sample means of the setting best on all parts, and the first setting's
means, each over all parts, the shared set and the generated parts) and a markdown table.
Scores of every (mesh, setting) are cached in ``bench/results/cache/loo`` (gitignored),
keyed by mesh file, setting and the segmenter's build, so reruns are cheap.

From Python, any candidates: ``run({"default": {}, "mine": lambda mesh: my_labels(mesh)})``
(a callable's cache key is its source text).

Run: ``.venv/bin/python bench/segmentation_loo.py [--candidates today] [--generated DIR]
[--variants noise0.0 ...] [--table-only]``; the bilateral normal filter's threshold:
``--candidates normal_filter --pool-levels``.
"""

from __future__ import annotations

import argparse
import hashlib
import inspect
import json
import sys
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np

import curvhist
from curvhist.evaluate import load_ground_truth, score_segmentation

sys.path.insert(0, str(Path(__file__).resolve().parent))
from segmentation_synthetic import DATA, VARIANTS  # noqa: E402 - the shared discovery

REPO = Path(__file__).resolve().parents[1]
GENERATED = REPO / "data" / "generated" / "parts"
CACHE = REPO / "bench" / "results" / "cache" / "loo"
SCORE_KEYS = ("f1", "one_primitive", "mean_iou", "regions", "primitives", "over", "under")
CRITERION = "mean of F1@0.5 and one-primitive share"

Setting = dict | Callable

#: Candidate settings the segmenter has today (python/curvhist/segment.py): the defaults and
#: one step either side of each tunable option, and each stage switched off.
TODAY: dict[str, Setting] = {
    "default": {},
    "curvature=signedmax": {"curvature": "signedmax"},
    "curvature=absmax": {"curvature": "absmax"},
    "noise_target=1.0": {"noise_target": 1.0},
    "noise_target=2.2": {"noise_target": 2.2},
    "valley_fraction=0.2": {"valley_fraction": 0.2},
    "valley_fraction=0.45": {"valley_fraction": 0.45},
    "min_region_faces=5": {"min_region_faces": 5},
    "min_region_faces=20": {"min_region_faces": 20},
    "erosion=1": {"erosion": 1},
    "erosion=3": {"erosion": 3},
    "max_rings=3": {"max_rings": 3},
    "bounded_growth=off": {"bounded_growth": False},
    "secondary_split=off": {"secondary_split": False},
    "crease_split=off": {"crease_split": False},
    "multiple_thresholds=off": {"multiple_thresholds": False},
}
#: The fit-verified refinement's constants, one step either side of each default (issue 9):
#: the Potts weight (data-term units; the default is the rule -ln(level) = 6.91, halved and
#: doubled here), the fit tests' level, the points per fit.
REFINE: dict[str, Setting] = {
    "default": {},
    "refine_smoothness=3.45": {"refine_smoothness": 3.45},
    "refine_smoothness=13.8": {"refine_smoothness": 13.8},
    "refine_level=0.01": {"refine_level": 0.01},
    "refine_level=0.0001": {"refine_level": 0.0001},
    "refine_fit_points=150": {"refine_fit_points": 150},
    "refine_fit_points=600": {"refine_fit_points": 600},
}


def filter_from_3_rings(mesh) -> np.ndarray:
    """``curvhist.segment`` with the bilateral normal filter from 3 rings of the scale rule."""
    seg = curvhist.segment(mesh, normal_filter="none")
    if seg.rings >= 3:
        seg = curvhist.segment(mesh, normal_filter="bilateral")
    return seg.labels


#: When to segment on bilaterally filtered normals (session 5): the default filters from 4
#: rings of the scale rule; choose with ``--pool-levels`` (the rule does not know the level).
NORMAL_FILTER: dict[str, Setting] = {
    "default": {},
    "filter_from_3_rings": filter_from_3_rings,
    "normal_filter=none": {"normal_filter": "none"},
}
CANDIDATES: dict[str, dict[str, Setting]] = {
    "today": TODAY,
    "refine": REFINE,
    "normal_filter": NORMAL_FILTER,
    "default": {"default": {}},
}


def discover_parts(shared: Path, generated: list[Path]) -> list[dict]:
    """Every part with a ``NAME.gt.json``: ``{"name", "set", "folder"}``, shared set first."""
    parts = []
    for folder, kind in [(shared, "dev")] + [(g, "new") for g in generated]:
        for path in sorted(Path(folder).glob("*.gt.json")):
            parts.append({"name": path.name[: -len(".gt.json")], "set": kind, "folder": folder})
    names = [p["name"] for p in parts]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise SystemExit(f"part names found twice: {', '.join(duplicates)}")
    return parts


def _segmenter_fingerprint() -> str:
    """Changes whenever the segmenter's code is rebuilt or edited."""
    digest = hashlib.sha256()
    segment_source = sys.modules[curvhist.segment.__module__].__file__
    for path in (Path(curvhist._core.__file__), Path(segment_source)):
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _setting_key(name: str, setting: Setting) -> str:
    if callable(setting):
        text = f"{name}:{getattr(setting, '__qualname__', '')}:{inspect.getsource(setting)}"
    else:
        text = json.dumps(setting, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _labels(mesh, setting: Setting) -> np.ndarray:
    if callable(setting):
        return np.asarray(setting(mesh))
    return curvhist.segment(mesh, **setting).labels


def _score(labels, truth) -> dict:
    s = score_segmentation(labels, truth)
    return {
        "f1": s.f1,
        "one_primitive": s.one_primitive_fraction,
        "mean_iou": s.mean_iou,
        "regions": s.region_count,
        "primitives": s.gt_count,
        "over": s.over_segmented,
        "under": s.under_segmented,
    }


def score_all(parts, variants, settings: dict[str, Setting], cache: Path | None) -> dict:
    """scores[(part, variant, setting)] = score dict, from the cache where possible."""
    fingerprint = _segmenter_fingerprint()
    scores = {}
    for part in parts:
        truth = None
        for variant in variants:
            mesh_path = part["folder"] / f"{part['name']}.{variant}.ply"
            stat = mesh_path.stat()
            mesh = None
            for name, setting in settings.items():
                key = hashlib.sha256(
                    f"{mesh_path.resolve()}:{stat.st_size}:{stat.st_mtime_ns}:{fingerprint}:"
                    f"{_setting_key(name, setting)}".encode()
                ).hexdigest()[:24]
                cached = cache / f"{part['name']}.{variant}.{key}.json" if cache else None
                if cached is not None and cached.is_file():
                    scores[part["name"], variant, name] = json.loads(cached.read_text())
                    continue
                if truth is None:
                    truth = load_ground_truth(part["folder"] / f"{part['name']}.gt.json")
                if mesh is None:
                    mesh = _load(mesh_path, truth)
                result = _score(_labels(mesh, setting), truth)
                scores[part["name"], variant, name] = result
                if cached is not None:
                    cached.parent.mkdir(parents=True, exist_ok=True)
                    cached.write_text(json.dumps(result))
    return scores


def _load(path: Path, truth):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        mesh = curvhist.load(path)
    if mesh.face_origin is not None or mesh.face_count != truth.face_count:
        raise SystemExit(f"{path.name}: repair changed the faces; labels misalign")
    return mesh


def criterion(score: dict) -> float:
    return 0.5 * (score["f1"] + score["one_primitive"])


def _best(names: list[str], parts: list[str], variants, scores) -> str:
    """The setting with the highest mean criterion over ``parts`` x ``variants`` (first wins
    ties, so the default stays unless another measures better)."""
    means = [np.mean([criterion(scores[p, v, n]) for p in parts for v in variants]) for n in names]
    return names[int(np.argmax(means))]


def _means(rows: list[dict]) -> dict:
    return {
        "parts": len(rows),
        **{k: float(np.mean([r[k] for r in rows])) for k in ("f1", "one_primitive", "mean_iou")},
    }


def _subset_means(rows: list[dict], sets: dict[str, str]) -> dict:
    out = {"all": _means(rows)}
    for kind in ("dev", "new"):
        chosen = [r for r in rows if sets[r["part"]] == kind]
        if chosen:
            out[kind] = _means(chosen)
    return out


def leave_one_part_out(parts, variants, settings, scores, pool_levels: bool = False) -> dict:
    """Choose per part (and per level unless ``pool_levels``) on the other parts; score it."""
    names = list(settings)
    part_names = [p["name"] for p in parts]
    sets = {p["name"]: p["set"] for p in parts}
    levels = [list(variants)] if pool_levels else [[v] for v in variants]
    rows, in_sample, first = [], {}, {}
    for level in levels:
        for p in part_names:
            others = [q for q in part_names if q != p]
            chosen = _best(names, others, level, scores)
            for v in level:
                rows.append(
                    {
                        "part": p,
                        "set": sets[p],
                        "variant": v,
                        "chosen": chosen,
                        **scores[p, v, chosen],
                        "first_setting": {
                            k: scores[p, v, names[0]][k] for k in ("f1", "one_primitive")
                        },
                    }
                )
        best_all = _best(names, part_names, level, scores)
        for v in level:
            in_sample[v] = {
                "setting": best_all,
                **_subset_means([{"part": p, **scores[p, v, best_all]} for p in part_names], sets),
            }
            first[v] = {
                "setting": names[0],
                **_subset_means([{"part": p, **scores[p, v, names[0]]} for p in part_names], sets),
            }
    loo = {v: _subset_means([r for r in rows if r["variant"] == v], sets) for v in variants}
    return {
        "rows": rows,
        "loo_means": loo,
        "in_sample_means": in_sample,
        "first_setting_means": first,
    }


def markdown(result: dict) -> str:
    lines = [
        f"Criterion: {result['criterion']}; chosen per "
        f"{'part (all levels pooled)' if result['pool_levels'] else 'part and noise level'} "
        "on the other parts.",
        "",
        "| part | set | noise | LOO-chosen setting | regions / primitives | one-primitive | F1 "
        "| first setting: one-prim | F1 |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in result["rows"]:
        lines.append(
            f"| {r['part']} | {r['set']} | {r['variant'][5:]} | {r['chosen']} "
            f"| {r['regions']} / {r['primitives']} | {r['one_primitive']:.3f} | {r['f1']:.3f} "
            f"| {r['first_setting']['one_primitive']:.3f} | {r['first_setting']['f1']:.3f} |"
        )
    lines += [
        "",
        "| noise | subset | LOO one-prim | LOO F1 | in-sample one-prim | in-sample F1 "
        "| in-sample setting | first-setting one-prim | first-setting F1 |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for v, loo in result["loo_means"].items():
        ins, first = result["in_sample_means"][v], result["first_setting_means"][v]
        for subset in ("dev", "new", "all"):
            if subset not in loo:
                continue
            lines.append(
                f"| {v[5:]} | {subset} ({loo[subset]['parts']}) "
                f"| **{loo[subset]['one_primitive']:.3f}** | **{loo[subset]['f1']:.3f}** "
                f"| {ins[subset]['one_primitive']:.3f} | {ins[subset]['f1']:.3f} "
                f"| {ins['setting']} | {first[subset]['one_primitive']:.3f} "
                f"| {first[subset]['f1']:.3f} |"
            )
    return "\n".join(lines)


def run(
    candidates: dict[str, Setting],
    shared=DATA,
    generated=(GENERATED,),
    variants=VARIANTS,
    cache: Path | None = CACHE,
    pool_levels: bool = False,
) -> dict:
    for folder in generated:
        if not Path(folder).is_dir():
            print(
                f"note: no generated parts at {folder} (build them with "
                "`.venv/bin/python -m bench.parts.generate`); using the others",
                file=sys.stderr,
            )
    parts = discover_parts(Path(shared), [Path(g) for g in generated if Path(g).is_dir()])
    if len(parts) < 2:
        raise SystemExit(f"need at least 2 parts for leave-one-part-out, found {len(parts)}")
    scores = score_all(parts, variants, candidates, cache)
    result = leave_one_part_out(parts, variants, candidates, scores, pool_levels)
    return {
        "criterion": CRITERION,
        "pool_levels": pool_levels,
        "settings": {n: (s if isinstance(s, dict) else "callable") for n, s in candidates.items()},
        "parts": [{"name": p["name"], "set": p["set"], "folder": str(p["folder"])} for p in parts],
        **result,
        "scores": {f"{p}|{v}|{n}": s for (p, v, n), s in scores.items()},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--candidates", choices=list(CANDIDATES), default="today")
    parser.add_argument("--data", type=Path, default=DATA, help="shared synthetic parts")
    parser.add_argument(
        "--generated",
        type=Path,
        action="append",
        help=f"generated parts folder (default {GENERATED.relative_to(REPO)})",
    )
    parser.add_argument("--variants", nargs="*", default=list(VARIANTS))
    parser.add_argument(
        "--pool-levels",
        action="store_true",
        help="one setting per left-out part for all noise levels",
    )
    parser.add_argument("--no-cache", action="store_true")
    parser.add_argument("--table-only", action="store_true")
    args = parser.parse_args()
    if not args.data.is_dir():
        raise SystemExit(f"no shared synthetic parts at {args.data}")
    result = run(
        CANDIDATES[args.candidates],
        args.data,
        args.generated or [GENERATED],
        args.variants,
        None if args.no_cache else CACHE,
        args.pool_levels,
    )
    if not args.table_only:
        print(json.dumps(result, indent=1))
    print(markdown(result))


if __name__ == "__main__":
    main()
