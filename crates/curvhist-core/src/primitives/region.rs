//! One region through the five steps of the primitive detection (module documentation of
//! [`super`]): the shared read-only context of a [`super::detect`] call and the per-region
//! driver, which gathers the region's points and samples and hands them from step to step.

use super::selection::Choice;
use super::statistics::region_statistics;
use super::{CurvatureView, PrimitiveOptions, RegionPrimitive};
use crate::fitting::{PrimitiveType, Shape};
use crate::linalg::principal_axes;
use crate::mesh::Mesh;
use crate::topology::Topology;
use crate::vec3::{add, cross, is_finite, normalized, scale, sub, Vec3};

/// What every region of one [`super::detect`] call reads.
pub(super) struct Context<'a> {
    pub(super) mesh: &'a Mesh,
    /// Vertex neighbours, for the residuals' correlation along edges (acceptance).
    pub(super) topology: &'a Topology,
    pub(super) curvature: &'a CurvatureView<'a>,
    pub(super) options: &'a PrimitiveOptions,
    pub(super) mean_edge: f64,
    /// The mesh's vertex noise sigma ([`super::vertex_noise`]), for the model selection's
    /// test against the measured noise; NaN when not measured.
    pub(super) vertex_noise: f64,
    /// Per vertex: its region's label, or a marker for border and unlabelled vertices.
    pub(super) vertex_region: &'a [i64],
    /// Per vertex: graph distance to the nearest border vertex (capped).
    pub(super) depth: &'a [u8],
}

/// A region's distinct vertices (ascending), their positions and their centroid.
pub(super) struct RegionPoints {
    pub(super) vertices: Vec<u32>,
    pub(super) points: Vec<Vec3>,
    pub(super) centroid: Vec3,
}

/// The point sets the fits use, all evenly strided subsamples.
pub(super) struct FitSamples {
    /// Vertices for the final fit of the chosen type (at most `max_fit_points`).
    pub(super) sample: Vec<Vec3>,
    /// Vertices for screening the five types (at most `screen_points`).
    pub(super) screen: Vec<Vec3>,
    /// Interior vertices (all vertices with a finite normal when the interior is tiny) and
    /// their normals, for the initial axes.
    pub(super) init_points: Vec<Vec3>,
    pub(super) init_normals: Vec<Vec3>,
    /// Face centroids and normals: exact planes of the tessellation, reliable where the
    /// region has (almost) no interior vertex, as on sparse CAD exports.
    pub(super) face_points: Vec<Vec3>,
    pub(super) face_normals: Vec<Vec3>,
    /// Few interior vertices: the face centroids seed the axis-based starts too.
    pub(super) sparse: bool,
}

impl Context<'_> {
    /// The primitive of the region `label` made of `faces`.
    pub(super) fn region(&self, label: i64, faces: &[u32]) -> RegionPrimitive {
        let vertices = self.region_vertices(faces);
        let mut out = RegionPrimitive::unmeasured(label, faces.len(), vertices.len());
        let Some((region, size)) = self.region_points(faces, vertices, &mut out) else {
            return out;
        };
        // Steps 1-3: interior, statistics and tolerances, curvature type.
        let (interior, erosion) = self.interior(label, &region.vertices);
        out.erosion = erosion;
        let (stats, small_axis) = region_statistics(
            self.curvature,
            &interior,
            self.mean_edge,
            Some(&self.options.histogram),
        );
        out.stats = stats;
        out.tolerances = self.tolerances(&stats, out.kind);
        let (curvature_kind, curvature_reason) = self.curvature_type(&stats, &out.tolerances);
        out.curvature_kind = curvature_kind;
        // Quality coefficient and the curvature-noise tolerance follow the curvature type.
        out.tolerances = self.tolerances(&stats, curvature_kind);
        // Step 4: fits and model selection (not after Ctrl-C: `detect` then returns Cancelled).
        if crate::cancel::is_requested() {
            return out;
        }
        let chosen =
            self.fit_and_select(faces, &region, (&interior, erosion), small_axis, &out, size);
        if crate::cancel::is_requested() {
            return out;
        }
        out.candidates = chosen.1;
        // Step 5: acceptance and noise.
        let Some(chosen) = chosen.0 else {
            out.type_reason = format!("{curvature_reason}; no primitive could be fitted");
            out.noise_sigma = out.tolerances.curvature_noise_sigma;
            out.noise_source = "curvature";
            return out;
        };
        self.accept(&mut out, &region, chosen, &curvature_reason);
        out
    }

    /// The shape [`Self::region`] reports for the region, by steps 1, 2 and 4 alone: the
    /// curvature histograms, tolerances and curvature type only word the reason (and the early
    /// stop, which then takes the full path), and the acceptance measures but never moves the
    /// fit.
    pub(super) fn region_shape(&self, label: i64, faces: &[u32]) -> Option<Shape> {
        if self.options.early_stop {
            return self.region(label, faces).shape;
        }
        let vertices = self.region_vertices(faces);
        let mut out = RegionPrimitive::unmeasured(label, faces.len(), vertices.len());
        let (region, size) = self.region_points(faces, vertices, &mut out)?;
        let (interior, erosion) = self.interior(label, &region.vertices);
        let (stats, small_axis) =
            region_statistics(self.curvature, &interior, self.mean_edge, None);
        out.stats = stats;
        let chosen =
            self.fit_and_select(faces, &region, (&interior, erosion), small_axis, &out, size);
        let (_, fit, _) = chosen.0?;
        Some(fit.shape.canonical(region.centroid, self.mean_normal(&region.vertices)))
    }

    /// The region's points and size, or `None` (with the reason in `out`) when it is degenerate.
    fn region_points(
        &self,
        faces: &[u32],
        vertices: Vec<u32>,
        out: &mut RegionPrimitive,
    ) -> Option<(RegionPoints, f64)> {
        let points: Vec<Vec3> =
            vertices.iter().map(|&v| self.mesh.vertices()[v as usize]).collect();
        if faces.len() < self.options.min_faces || vertices.len() < 4 {
            out.type_reason = format!(
                "degenerate: {} faces, {} vertices (at least {} faces needed)",
                faces.len(),
                vertices.len(),
                self.options.min_faces
            );
            return None;
        }
        let (centroid, spread, _) = principal_axes(&points);
        let flat_enough = spread[2] > 0.0 && spread[1] > 1e-12 * spread[2];
        if !flat_enough {
            out.type_reason = "degenerate: collinear or coincident points".into();
            return None;
        }
        let size = 2.0 * (spread[0] + spread[1] + spread[2]).sqrt().max(self.mean_edge);
        Some((RegionPoints { vertices, points, centroid }, size))
    }

    /// Step 4: screen the five types, select, refine the choice; also the robust scale of
    /// every type screened.
    fn fit_and_select(
        &self,
        faces: &[u32],
        region: &RegionPoints,
        (interior, erosion): (&[u32], usize),
        small_axis: Option<Vec3>,
        out: &RegionPrimitive,
        size: f64,
    ) -> (Option<Choice>, Vec<(PrimitiveType, f64)>) {
        let samples = self.fit_samples(faces, region, interior, erosion);
        let fits = self.screen(&samples, small_axis, out, size);
        let candidates = fits.iter().map(|(k, f)| (*k, f.robust_scale)).collect();
        let (stats, curvature_kind) = (&out.stats, out.curvature_kind);
        let chosen = self.select(
            &fits,
            &samples.screen,
            (&samples.face_points, self.tie_normals(&samples)),
            curvature_kind,
            stats.small_median,
            size,
        );
        let chosen = self.refine_choice(chosen, &fits, &samples, curvature_kind, stats, size);
        (chosen, candidates)
    }

    /// Distinct vertices of `faces`, ascending.
    fn region_vertices(&self, faces: &[u32]) -> Vec<u32> {
        let mesh_faces = self.mesh.faces();
        let mut vertices: Vec<u32> = faces.iter().flat_map(|&f| mesh_faces[f as usize]).collect();
        vertices.sort_unstable();
        vertices.dedup();
        vertices
    }

    /// Strided samples of the region for the fits: all vertices for fitting, interior vertices
    /// and normals for initial axes, face centroids and normals for sparse regions.
    fn fit_samples(
        &self,
        faces: &[u32],
        region: &RegionPoints,
        interior: &[u32],
        erosion: usize,
    ) -> FitSamples {
        let RegionPoints { vertices, points, .. } = region;
        let normals = self.curvature.normals;
        let stride = vertices.len().div_ceil(self.options.max_fit_points.max(10));
        let sample: Vec<Vec3> = points.iter().step_by(stride).copied().collect();
        let screen_stride = vertices.len().div_ceil(self.options.screen_points.max(10));
        let screen: Vec<Vec3> = points.iter().step_by(screen_stride).copied().collect();
        let init_vertices: Vec<u32> = if interior.len() >= 10 {
            interior.to_vec()
        } else {
            vertices.iter().copied().filter(|&v| is_finite(normals[v as usize])).collect()
        };
        let init_stride = init_vertices.len().div_ceil(self.options.max_fit_points.max(10)).max(1);
        let init_points: Vec<Vec3> = init_vertices
            .iter()
            .step_by(init_stride)
            .map(|&v| self.mesh.vertices()[v as usize])
            .collect();
        let init_normals: Vec<Vec3> =
            init_vertices.iter().step_by(init_stride).map(|&v| normals[v as usize]).collect();
        let (face_points, face_normals) = self.face_samples(faces);
        let sparse = erosion <= 1 || interior.len() * 2 < vertices.len();
        FitSamples { sample, screen, init_points, init_normals, face_points, face_normals, sparse }
    }

    /// Centroids and unit normals of a strided subsample of `faces` (degenerate faces skipped).
    fn face_samples(&self, faces: &[u32]) -> (Vec<Vec3>, Vec<Vec3>) {
        let mesh_faces = self.mesh.faces();
        let face_stride = faces.len().div_ceil(self.options.screen_points.max(10));
        let mut face_points = Vec::new();
        let mut face_normals = Vec::new();
        for &f in faces.iter().step_by(face_stride) {
            let [a, b, c] = mesh_faces[f as usize].map(|i| self.mesh.vertices()[i as usize]);
            let n = cross(sub(b, a), sub(c, a));
            if let Some(n) = normalized(n) {
                face_points.push(scale(add(add(a, b), c), 1.0 / 3.0));
                face_normals.push(n);
            }
        }
        (face_points, face_normals)
    }

    /// Sum of the finite vertex normals of `vertices`: the region's outward side.
    pub(super) fn mean_normal(&self, vertices: &[u32]) -> Vec3 {
        let mut n = [0.0; 3];
        for &v in vertices {
            let m = self.curvature.normals[v as usize];
            if is_finite(m) {
                n = add(n, m);
            }
        }
        n
    }
}
