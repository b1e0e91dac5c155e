"""Errors of fitted primitive parameters against the ground truth's (README "parameter
errors"): angles in degrees, distances in mesh units, relative errors as fractions."""

from __future__ import annotations

import math

import numpy as np


def _vector(params: dict, key: str) -> np.ndarray:
    value = np.asarray(params[key], dtype=np.float64).reshape(-1)
    if value.shape != (3,) or not np.all(np.isfinite(value)):
        raise ValueError(f"{key} is not a finite 3-vector")
    return value


def _direction(params: dict, key: str) -> np.ndarray:
    value = _vector(params, key)
    norm = np.linalg.norm(value)
    if norm == 0:
        raise ValueError(f"{key} is the zero vector")
    return value / norm


def _scalar(params: dict, key: str) -> float:
    value = float(params[key])
    if not math.isfinite(value):
        raise ValueError(f"{key} is not finite")
    return value


def _angle_deg(a: np.ndarray, b: np.ndarray, *, signed: bool) -> float:
    """Angle between unit vectors; ``signed=False`` compares lines (|cos|), 0..90 deg."""
    dot = float(np.dot(a, b))
    sine = float(np.linalg.norm(np.cross(a, b)))
    return math.degrees(math.atan2(sine, dot if signed else abs(dot)))


def _line_distance(point: np.ndarray, origin: np.ndarray, axis: np.ndarray) -> float:
    offset = point - origin
    return float(np.linalg.norm(offset - np.dot(offset, axis) * axis))


def _relative(estimate: float, truth: float) -> float:
    return abs(estimate - truth) / abs(truth) if truth else math.nan


def _plane_params(params: dict) -> tuple[np.ndarray, float]:
    raw = _vector(params, "normal")
    norm = np.linalg.norm(raw)
    if norm == 0:
        raise ValueError("normal is the zero vector")
    if "offset" in params:
        return raw / norm, _scalar(params, "offset") / norm
    return raw / norm, float(np.dot(raw / norm, _vector(params, "point")))


def _half_angle(params: dict) -> float:
    if "half_angle" in params:
        return _scalar(params, "half_angle")
    return math.radians(_scalar(params, "half_angle_deg"))


def parameter_errors(kind: str, pred: dict, truth: dict, points: np.ndarray | None) -> dict:
    """Errors of predicted parameters ``pred`` against GT ``truth`` of one primitive ``kind``.

    ``points`` (n, 3): the clean-mesh vertices of the GT unit (for the plane's mean distance,
    the cone's radius at the region's mean height and the axis point nearest the face); None
    skips those. Angles in degrees, distances in mesh units, relative errors as fractions
    (README "parameter errors"):

    * plane: ``normal_angle_deg`` (sign-free: a plane is the same with either normal),
      ``mean_distance`` of the GT face vertices to the predicted plane;
    * cylinder: ``radius_rel_error``, ``axis_angle_deg`` (sign-free), ``axis_distance`` (of the
      GT axis point nearest the face centroid to the predicted axis);
    * sphere: ``radius_rel_error``, ``center_distance``;
    * cone: ``radius_rel_error`` at the GT face's mean height, ``half_angle_error_deg``,
      ``axis_angle_deg`` (signed: the axis points from the apex into the cone),
      ``apex_distance``;
    * torus: ``major_radius_rel_error``, ``minor_radius_rel_error``, ``axis_angle_deg``
      (sign-free), ``center_distance``.

    Raises KeyError or ValueError when a parameter is missing or malformed.
    """
    centroid = points.mean(axis=0) if points is not None and len(points) else None
    if kind == "plane":
        normal, offset = _plane_params(pred)
        true_normal, _ = _plane_params(truth)
        out = {"normal_angle_deg": _angle_deg(normal, true_normal, signed=False)}
        if points is not None and len(points):
            out["mean_distance"] = float(np.abs(points @ normal - offset).mean())
        return out
    if kind == "cylinder":
        axis, true_axis = _direction(pred, "axis"), _direction(truth, "axis")
        true_point = _vector(truth, "point")
        if centroid is not None:
            true_point = true_point + np.dot(centroid - true_point, true_axis) * true_axis
        return {
            "radius_rel_error": _relative(_scalar(pred, "radius"), _scalar(truth, "radius")),
            "axis_angle_deg": _angle_deg(axis, true_axis, signed=False),
            "axis_distance": _line_distance(true_point, _vector(pred, "point"), axis),
        }
    if kind == "sphere":
        return {
            "radius_rel_error": _relative(_scalar(pred, "radius"), _scalar(truth, "radius")),
            "center_distance": float(
                np.linalg.norm(_vector(pred, "center") - _vector(truth, "center"))
            ),
        }
    if kind == "cone":
        apex, true_apex = _vector(pred, "apex"), _vector(truth, "apex")
        axis, true_axis = _direction(pred, "axis"), _direction(truth, "axis")
        half, true_half = _half_angle(pred), _half_angle(truth)
        out = {
            "half_angle_error_deg": abs(math.degrees(half - true_half)),
            "axis_angle_deg": _angle_deg(axis, true_axis, signed=True),
            "apex_distance": float(np.linalg.norm(apex - true_apex)),
        }
        if centroid is not None:
            true_radius = float(np.dot(centroid - true_apex, true_axis)) * math.tan(true_half)
            radius = float(np.dot(centroid - apex, axis)) * math.tan(half)
            out["radius_rel_error"] = _relative(radius, true_radius)
        return out
    if kind == "torus":
        return {
            "major_radius_rel_error": _relative(
                _scalar(pred, "major_radius"), _scalar(truth, "major_radius")
            ),
            "minor_radius_rel_error": _relative(
                _scalar(pred, "minor_radius"), _scalar(truth, "minor_radius")
            ),
            "axis_angle_deg": _angle_deg(
                _direction(pred, "axis"), _direction(truth, "axis"), signed=False
            ),
            "center_distance": float(
                np.linalg.norm(_vector(pred, "center") - _vector(truth, "center"))
            ),
        }
    return {}
