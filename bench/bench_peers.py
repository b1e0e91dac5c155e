"""Accuracy and speed of curvhist's principal curvatures against libigl and MeshLab.

All methods run in the same process on the same in-memory meshes: the analytic torus of
``bench_pipeline.py`` (R = 10, r = 3, jittered grid, random diagonals) at about 100K and 1M
triangles, clean and with Gaussian noise of 0.05 and 0.15 mean edge lengths along the normal.
The truth of a vertex is that of its foot point on the torus: ``kmax = 1/r`` (around the tube),
``kmin = cos(v) / (R + r cos(v))`` (around the axis), convex positive with outward normals.

Methods:

* ``curvhist rings=k``: ``curvhist.curvature(curvhist.Mesh(V, F), rings=k)`` (Max normals);
* ``libigl radius=k``: ``igl.principal_curvature(V, F, radius=k)`` (quadric fit on the k-ring;
  5 is libigl's default, 2 its minimum);
* ``meshlab <method>``: pymeshlab filter ``compute_curvature_principal_directions_per_vertex``
  with ``method`` = 'Taubin approximation', 'Normal Cycles' and (MeshLab's default)
  'Quadric Fitting'. The filter returns one value per call, chosen by ``curvcolormethod``
  ('Min Curvature' / 'Max Curvature'), so it is called twice; ``seconds`` is one call plus
  building the MeshSet, ``seconds_both`` both calls.

Sign conventions: every method's two values are multiplied by the sign that makes their mean
positive on the convex outer part of the torus (cos v > 0.5, where both true curvatures are
positive), then sorted so that ``kmin <= kmax``; the sign found and how often the method's own
'max' output was the smaller value are reported.

Errors are ``|k_est - k_true| x e`` (normalized curvature; e = mean edge length of the mesh the
method saw), median and 90th percentile over the vertices with a finite estimate.

Run (JSON to stdout, a markdown table to stderr)::

    .venv/bin/pip install libigl pymeshlab   # optional bench dependencies
    .venv/bin/python bench/bench_peers.py --json-out bench/results/peers.json
"""

from __future__ import annotations

import argparse
import sys
import warnings

import numpy as np

from _common import add_json_out, emit, machine_info, timed
from bench_pipeline import noisy_torus, parse_size
from curvhist.geometry import mean_edge_length

MESHLAB_FILTER = "compute_curvature_principal_directions_per_vertex"
MESHLAB_METHODS = ("Taubin approximation", "Normal Cycles", "Quadric Fitting")


def run_curvhist(vertices, faces, rings):
    import curvhist

    def compute():
        mesh = curvhist.Mesh(vertices, faces)
        curv = curvhist.curvature(mesh, rings=rings)
        return curv.kmin, curv.kmax

    (low, high), seconds = timed(compute)
    return {
        "values": (low, high),
        "seconds": seconds,
        "convention": "kmin <= kmax, convex positive (outward normals)",
    }


def run_libigl(vertices, faces, radius):
    import igl

    vertices = np.ascontiguousarray(vertices, np.float64)
    faces = np.ascontiguousarray(faces, np.int64)
    result, seconds = timed(lambda: igl.principal_curvature(vertices, faces, radius=radius))
    _pd1, _pd2, pv1, pv2 = result[:4]
    bad = len(result[4]) if len(result) > 4 else None
    return {
        "values": (np.asarray(pv2), np.asarray(pv1)),
        "seconds": seconds,
        "bad_vertices": bad,
        "convention": "PV1 = maximal, PV2 = minimal curvature",
    }


def run_meshlab(vertices, faces, method):
    import pymeshlab

    values, seconds = {}, {}
    for mode in ("Min Curvature", "Max Curvature"):

        def compute(mode=mode):
            meshes = pymeshlab.MeshSet()
            meshes.add_mesh(pymeshlab.Mesh(vertices, faces))
            meshes.apply_filter(MESHLAB_FILTER, method=method, curvcolormethod=mode)
            mesh = meshes.current_mesh()
            if mesh.vertex_number() != len(vertices):
                raise RuntimeError(f"MeshLab changed the vertex count ({mesh.vertex_number()})")
            return mesh.vertex_scalar_array().astype(np.float64)

        values[mode], seconds[mode] = timed(compute)
    return {
        "values": (values["Min Curvature"], values["Max Curvature"]),
        "seconds": seconds["Min Curvature"],
        "seconds_both": sum(seconds.values()),
        "convention": "vertex quality after curvcolormethod 'Min Curvature' / 'Max Curvature'",
    }


def align(low, high, convex_mask):
    """Sign that makes the values positive on the convex part, then sort into (kmin, kmax)."""
    mean = 0.5 * (low + high)
    sign = 1.0 if np.nanmedian(mean[convex_mask]) >= 0 else -1.0
    a, b = sign * low, sign * high
    finite = np.isfinite(a) & np.isfinite(b)
    swapped = float(np.mean(a[finite] > b[finite]))
    return np.minimum(a, b), np.maximum(a, b), sign, swapped


def errors(kmin, kmax, true_kmin, true_kmax, edge):
    finite = np.isfinite(kmin) & np.isfinite(kmax)
    out = {"finite_vertices": int(finite.sum()), "nonfinite_vertices": int((~finite).sum())}
    for name, est, true in (("kmin", kmin, true_kmin), ("kmax", kmax, true_kmax)):
        error = np.abs(est[finite] - true[finite]) * edge
        out[f"{name}_median"] = float(np.median(error))
        out[f"{name}_p90"] = float(np.percentile(error, 90))
        out[f"{name}_bias"] = float(np.median((est[finite] - true[finite]) * edge))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", default="100k,1m", help="triangle counts (default 100k,1m)")
    parser.add_argument(
        "--noise",
        default="0,0.05,0.15",
        help="normal noise levels in mean edge lengths (default 0,0.05,0.15)",
    )
    parser.add_argument("--curvhist-rings", default="1,2,3")
    parser.add_argument("--libigl-radius", default="2,5")
    add_json_out(parser)
    args = parser.parse_args(argv)

    methods = [
        (f"curvhist rings={k}", run_curvhist, int(k))
        for k in args.curvhist_rings.split(",")
        if k.strip()
    ]
    unavailable = {}
    try:
        import igl

        methods += [
            (f"libigl radius={k}", run_libigl, int(k))
            for k in args.libigl_radius.split(",")
            if k.strip()
        ]
        igl_version = getattr(igl, "__version__", None)
    except ImportError as error:
        unavailable["libigl"] = str(error)
        igl_version = None
    try:
        import pymeshlab

        methods += [(f"meshlab {m}", run_meshlab, m) for m in MESHLAB_METHODS]
        meshlab_version = getattr(pymeshlab, "__version__", None)
    except ImportError as error:
        unavailable["pymeshlab"] = str(error)
        meshlab_version = None
    try:
        from importlib.metadata import version

        igl_version = igl_version or (version("libigl") if "libigl" not in unavailable else None)
        meshlab_version = meshlab_version or (
            version("pymeshlab") if "pymeshlab" not in unavailable else None
        )
    except Exception:  # metadata is informative only
        pass

    rows = []
    for size in (parse_size(s) for s in args.sizes.split(",")):
        nc_scale = None
        for noise in (float(s) for s in args.noise.split(",")):
            vertices, faces, true_kmin, true_kmax, _clean_edge = noisy_torus(size, noise)
            edge = mean_edge_length(vertices, faces)
            convex = true_kmin > 0.5 * true_kmin.max()
            print(f"[{len(faces)} triangles, noise {noise}]", file=sys.stderr, flush=True)
            for label, runner, parameter in methods:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    result = runner(vertices, faces, parameter)
                low, high = result.pop("values")
                kmin, kmax, sign, swapped = align(low, high, convex)
                row = {
                    "method": label,
                    "triangles": len(faces),
                    "vertices": len(vertices),
                    "noise_over_mean_edge": noise,
                    "mean_edge_length": edge,
                    "sign_applied": sign,
                    "share_max_output_below_min_output": swapped,
                    **result,
                    **errors(kmin, kmax, true_kmin, true_kmax, edge),
                }
                if label == "meshlab Normal Cycles":
                    # MeshLab's normal-cycle values grow with the square of the mesh scale (they
                    # are integrated over a vertex area, not divided by it). Report also the
                    # errors after one constant rescale fitted on the first (clean) noise level
                    # of this size: an oracle correction, not a setting a user has.
                    if nc_scale is None:
                        nc_scale = float(np.nanmedian(kmax / true_kmax))  # first noise level
                    row["oracle_scale"] = nc_scale
                    row["oracle_scaled"] = errors(
                        kmin / nc_scale, kmax / nc_scale, true_kmin, true_kmax, edge
                    )
                rows.append(row)
                print(
                    f"  {label:28s} {row['seconds']:7.2f}s  kmin {row['kmin_median']:.4f}/"
                    f"{row['kmin_p90']:.4f}  kmax {row['kmax_median']:.4f}/{row['kmax_p90']:.4f}",
                    file=sys.stderr,
                    flush=True,
                )

    document = {
        "benchmark": "bench_peers",
        "mesh": "torus R=10 r=3, jittered grid (0.15 cell), random diagonals, normal noise",
        "units": "errors: |k_est - k_true| x mean edge length (normalized curvature); "
        "the paper's kernel width is h = 0.01 in these units",
        "sign_note": "each method's values are multiplied by the sign that makes them positive on "
        "the convex outer torus (sign_applied), then sorted into kmin <= kmax",
        "versions": {"libigl": igl_version, "pymeshlab": meshlab_version},
        "unavailable": unavailable,
        "machine": machine_info(),
        "results": rows,
    }
    emit(document, args.json_out)
    print(markdown(rows), file=sys.stderr)
    return 0


def markdown(rows: list[dict]) -> str:
    lines = [
        "| triangles | noise | method | seconds | kmin med / p90 | kmax med / p90 |",
        "|---|---|---|---|---|---|",
    ]
    for row in rows:
        variants = [(row["method"], row)]
        if "oracle_scaled" in row:
            variants.append((row["method"] + " (oracle-scaled)", row["oracle_scaled"]))
        for label, err in variants:
            lines.append(
                f"| {row['triangles']} | {row['noise_over_mean_edge']} | {label} | "
                f"{row['seconds']:.2f} | {err['kmin_median']:.4f} / {err['kmin_p90']:.4f} | "
                f"{err['kmax_median']:.4f} / {err['kmax_p90']:.4f} |"
            )
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
