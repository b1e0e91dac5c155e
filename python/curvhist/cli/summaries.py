"""What the subcommands print: the one-screen summary of ``analyze``, a histogram's summary and
the evaluation scores. Every threshold printed is read from the settings the scores were
computed with, never restated here."""

from __future__ import annotations

from pathlib import Path

from ..jsonsafe import field_of


def format_histogram(name: str, histogram) -> str:
    peaks = ", ".join(f"{p:+.3f}" for p in histogram.peaks) or "none"
    valleys = ", ".join(f"{v:+.3f}" for v in histogram.valleys) or "none"
    lines = [
        f"{name:>5}: mean {histogram.mean:+.4f}  std {histogram.std:.4f}  "
        f"({histogram.sample_count} values)",
        f"       peaks   {peaks}",
        f"       valleys {valleys}",
    ]
    if histogram.mixture is not None:
        parts = ", ".join(
            f"{w:.2f} x N({m:+.3f}, {s:.3f})"
            for w, m, s in zip(
                histogram.mixture.weights, histogram.mixture.means, histogram.mixture.stds
            )
        )
        lines.append(f"       mixture {parts}  [{histogram.mixture.iterations} EM iterations]")
    return "\n".join(lines)


def format_segmentation(name: str, result, written: dict) -> str:
    """Two lines after ``segment``: regions, edge faces, the rings used, time; the files."""
    edges = int((result.labels < 0).sum())
    return (
        f"{name}: {result.region_count} regions, {edges} edge faces, "
        f"curvature rings {result.rings}, {result.seconds:.3f} s\n"
        f"results: {', '.join(str(p) for p in written.values())}"
    )


def format_primitives(found, paths: list) -> str:
    """Two lines after ``primitives``: regions by type, extracted, noise; the files."""
    counts: dict[str, int] = {}
    for p in found:
        counts[p.type] = counts.get(p.type, 0) + 1
    summary = ", ".join(f"{n} {t}" for t, n in sorted(counts.items()))
    return (
        f"{len(found)} regions ({summary}); {found.extracted} extracted; "
        f"noise sigma {found.noise_sigma:.4g}\n"
        f"results: {', '.join(str(p) for p in paths)}"
    )


def _short_histogram(name: str, histogram) -> str:
    peaks = " ".join(f"{p:+.3f}" for p in histogram.peaks[:6]) or "none"
    more = f" (+{len(histogram.peaks) - 6})" if len(histogram.peaks) > 6 else ""
    mixture = f", mixture {len(histogram.mixture)}" if histogram.mixture is not None else ""
    return (
        f"  {name:<6} mean {histogram.mean:+.4f} std {histogram.std:.4f}; "
        f"{len(histogram.peaks)} peaks {peaks}{more}; {len(histogram.valleys)} valleys{mixture}"
    )


def _region_line(result) -> str:
    regions = list(field_of(result.segmentation, "regions", default=[]))
    kinds: dict[str, int] = {}
    for primitive in result.primitives or []:
        kind = str(field_of(primitive, "type"))
        kinds[kind] = kinds.get(kind, 0) + 1
    by_type = ", ".join(f"{n} {k}" for k, n in sorted(kinds.items()))
    return f"regions    {len(regions)}" + (f" ({by_type})" if by_type else "")


def _timing_line(timings: dict[str, float]) -> str:
    stages = {k: v for k, v in timings.items() if not k.startswith("write_") and k != "report"}
    writing = timings.get("report", sum(v for k, v in timings.items() if k.startswith("write_")))
    timing = ", ".join(f"{stage} {seconds:.3f}" for stage, seconds in stages.items())
    return f"time (s)   {timing}, writing {writing:.3f}"


def format_summary(result, written: dict | None = None) -> str:
    """The one-screen summary printed after ``analyze`` (about 15 lines); ``written`` is
    :func:`~curvhist.report.write_analysis`'s result, whose ``timings`` include the writes."""
    mesh, curv = result.mesh, result.curvature
    topo = mesh.topology
    lines = [
        f"mesh       {Path(mesh.source or 'mesh').name}: {mesh.vertex_count} vertices, "
        f"{mesh.face_count} faces, mean edge {mesh.mean_edge_length:.4g}",
        f"topology   {topo['boundary_edge_count']} boundary edges, "
        f"{topo['non_manifold_edge_count']} non-manifold edges, "
        f"{mesh.repairs.components} components",
        f"repairs    {mesh.repairs.describe()}",
        f"curvature  {curv.rings}-ring Beniere estimator, {curv.undefined_count} undefined "
        "vertices",
        "histograms normalized curvature (x mean edge length):",
    ]
    lines += [_short_histogram(name, h) for name, h in result.histograms.items()]
    if result.segmentation is not None:
        lines.append(_region_line(result))
    if result.quality is not None:
        lines.append(f"quality    {field_of(result.quality, 'verdict')}{_surface(result.quality)}")
    lines.append(_timing_line(getattr(written, "timings", None) or result.timings))
    if written:
        lines.append("written    " + " ".join(sorted(Path(p).name for p in written.values())))
        lines.append(f"in         {Path(written['report']).parent}")
        if "html" in written:
            lines.append(f"open       {written['html']}")
    return "\n".join(lines)


_UNIT_NAMES = {"group": "groups", "cad_face": "CAD faces", "segment": "segments"}


def _segmentation_lines(gt: dict, seg: dict) -> list[str]:
    """The segmentation scores, each threshold as ``seg["settings"]`` has it."""
    unit = _UNIT_NAMES.get(gt["unit"], "units")
    settings = seg["settings"]
    pct = "{:.1%}".format
    tiny = f"{settings['min_region_fraction']:.1%}"
    return [
        f"regions       {seg['region_count']} (>= {tiny} of the area; {seg['region_count_all']} "
        f"in all) vs {seg['gt_count_min_area']} GT {unit} >= {tiny} ({seg['gt_count']} in "
        f"all); unassigned area {pct(seg['unassigned_area_fraction'])}",
        f"one-primitive {seg['one_primitive_count']}/{seg['region_count']} = "
        f"{pct(seg['one_primitive_fraction'])} (>= {settings['purity']:.0%} of the area in one "
        "GT unit)",
        f"matching      mean IoU {seg['mean_iou']:.3f}, precision {seg['precision']:.3f}, "
        f"recall {seg['recall']:.3f}, F1 {seg['f1']:.3f} ({seg['true_positives']} pairs "
        f"with IoU >= {settings['iou_threshold']:g})",
        f"Hoover T={settings['hoover_threshold']:g}  {seg['correct_detections']} correct, "
        f"{seg['over_segmented']} over-, {seg['under_segmented']} under-segmented, "
        f"{seg['missed']} missed, {seg['noise']} noise",
    ]


def _primitive_lines(primitives: dict) -> list[str]:
    accuracy = primitives["type_accuracy"]
    shown = "n/a" if accuracy is None else f"{accuracy:.1%}"
    lines = [f"types         accuracy {shown} on {primitives['matched_pairs']} pairs"]
    for kind, errors in primitives["parameter_errors"].items():
        parts = ", ".join(
            f"{name} {stats['median']:.3g}"
            for name, stats in errors.items()
            if isinstance(stats, dict) and stats.get("median") is not None
        )
        lines.append(f"  {kind:<11} ({errors['count']}) median {parts}")
    return lines


def _noise_line(noise: dict) -> str:
    if "reason" in noise:
        return f"noise         sigma_est {noise['sigma_est']:.4g} mm: {noise['reason']}"
    relative = "n/a" if noise["rel_error"] is None else f"{noise['rel_error']:.1%}"
    return (
        f"noise         sigma_est {noise['sigma_est']:.4g} vs {noise['sigma']:.4g} mm: "
        f"error {noise['abs_error']:.3g} mm ({relative}, "
        f"{noise['error_over_mean_edge']:.3g} x mean edge)"
    )


def format_evaluation(result: dict) -> str:
    """Human summary of a :func:`curvhist.evaluate.evaluate_files` result."""
    gt, seg = result["ground_truth"], result["segmentation"]
    unit = _UNIT_NAMES.get(gt["unit"], "units")
    variant = f", variant {gt['variant']}" if gt.get("variant") else ""
    lines = [f"ground truth  {gt['name']}: {gt['units']} {unit}, {gt['faces']} faces{variant}"]
    lines += _segmentation_lines(gt, seg)
    if result.get("primitives"):
        lines += _primitive_lines(result["primitives"])
    if result.get("noise"):
        lines.append(_noise_line(result["noise"]))
    return "\n".join(lines)


def _surface(quality) -> str:
    """`` (exact tessellation: ...)`` when the spread comes from facets, not from noise."""
    from ..report.document import surface_assessment

    ratio = field_of(quality, "noise_sigma_over_mean_edge", default=None)
    bandwidth = field_of(quality, "bandwidth", default=None)
    surface = surface_assessment(
        {"noise_sigma_over_mean_edge": ratio, "bandwidth": bandwidth, "verdict": None}
    )
    if surface["kind"] != "tessellation":
        return ""
    return " (exact tessellation: the curvature spread comes from the facets, not from noise)"
