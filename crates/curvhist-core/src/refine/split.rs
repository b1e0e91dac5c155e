//! Splitting a region that mixes primitives into parts that each fit one primitive.
//!
//! The histogram segmentation (paper Section 4.1) proposes regions; on noisy meshes some of them
//! hold two or more primitives (a plane and its fillet, a hole and its countersink), because
//! the curvature scale that tames the noise blurs the boundary between them. Moving boundary
//! faces cannot separate such a region; splitting it can. [`split_region`] does that with the
//! fitted primitives alone, inside the region:
//!
//! 1. **Proposals by fit-driven region growing** (the idea of Efficient RANSAC, Schnabel et al.
//!    2007, restricted to the region and with deterministic seeds): small seed patches spread
//!    over the region are scored by the residual of a closed-form plane or sphere; the best
//!    seeds are grown across the face graph while a face lies within the noise of the refitted
//!    primitive (distance and normal), the primitive's type being chosen again (F test) after
//!    every growth pass, until the part stops growing. The largest part is taken and the rest
//!    of the region searched again.
//! 2. **Assignment** (a Lloyd iteration as in Variational Shape Approximation, Cohen-Steiner et
//!    al. 2004): every face goes to the primitive of least energy (squared distance and normal
//!    angle in noise units) plus a smoothness term over the face graph (iterated conditional
//!    modes, as the energy of PEARL, Isack and Boykov 2012, without graph cuts); the
//!    primitives are refitted on their faces and the faces assigned again.
//! 3. **Clean-up**: every part is connected; parts under [`MIN_PART_FACES`] go to the
//!    neighbouring part they share most edges with.
//! 4. **Verdict**: the split stands only if the parts explain at least [`EXPLAINED_SHARE`] of
//!    the region's area (faces within the noise of their part's primitive), so a free-form
//!    region is never shattered into small primitives: it is left whole (empty result).
//!
//! Everything runs sequentially in a fixed order with total-order tie breaks, so the result
//! does not depend on the thread count; callers may run regions in parallel.

use crate::fitting::{
    fit_best, init_cone, init_cylinder, init_plane, init_sphere, init_torus, refine, Fit,
    FitOptions, Prepared, PrimitiveType, Shape,
};
use crate::linalg::principal_axes;
use crate::mesh::Mesh;
use crate::topology::Topology;
use crate::vec3::{add, cross, dot, norm, normalized, scale, sub};
use crate::Vec3;

/// What [`split_region`] needs about the mesh and its noise.
pub struct SplitContext<'a> {
    pub mesh: &'a Mesh,
    pub topology: &'a Topology,
    /// Unit normal per face of `mesh` (NaN for degenerate faces).
    pub face_normals: &'a [Vec3],
    /// Standard deviation of the vertex displacement along the normal, mesh units.
    pub noise_sigma: f64,
    /// Mean edge length of the mesh, mesh units.
    pub mean_edge: f64,
}

/// Smallest part kept on its own, faces (smaller pieces join a neighbouring part).
pub const MIN_PART_FACES: usize = 40;
/// Share of the region's area the parts must explain for a split to stand.
pub const EXPLAINED_SHARE: f64 = 0.9;
/// Faces per seed patch.
const SEED_PATCH_FACES: usize = 16;
/// Seed patches scored per proposal round.
const SEED_CANDIDATES: usize = 24;
/// Best-scored seeds grown per proposal round (the largest part wins).
const SEEDS_GROWN: usize = 3;
/// Most primitives proposed in one region.
const MAX_PARTS: usize = 12;
/// Vertices (and face centroids) a fit uses at most, strided over the part.
const MAX_FIT_POINTS: usize = 200;
/// Growth passes per seed (each followed by a refit).
const GROWTH_ROUNDS: usize = 6;
/// Type upgrades tried per seed, and the growth an upgrade must bring (consensus ratio; 1.3
/// lost 0.05 one-primitive share at noise 0.3 on the synthetic set).
const UPGRADES: usize = 2;
const UPGRADE_GAIN: f64 = 1.15;
/// Lloyd rounds of the assignment (assign, refit).
const ASSIGN_ROUNDS: usize = 2;
/// Sweeps of iterated conditional modes per assignment.
const ICM_SWEEPS: usize = 4;
/// Smoothness cost per face neighbour with another label, in units of squared noise sigmas.
const SMOOTHNESS: f64 = 2.0;
/// F statistic per extra parameter above which a more complex primitive type is needed.
const F_CRITICAL: f64 = 16.0;
/// A face is within the noise at this many standard deviations (of its distance, of its tilt).
const DISTANCE_SIGMAS: f64 = 3.0;
const TILT_SIGMAS: f64 = 3.5;
/// Faces per patch of the lack-of-fit test.
const LACK_OF_FIT_PATCH_FACES: usize = 12;
/// Largest lack-of-fit ratio of a part of a split (1 for pure noise).
const LACK_OF_FIT: f64 = 3.0;
/// Tests for "one primitive explains these faces" (the whole region, or the union of two
/// parts to merge): share of the area within the noise (pure noise leaves about 0.5% of the
/// faces outside) and lack-of-fit ratio. The same levels as the verdict's: 0.95 and 2.0
/// lowered the one-primitive share of the synthetic set at noise 0.15 / 0.3 from 0.679 / 0.468
/// to 0.661 / 0.420 (fewer merges).
const ONE_PRIMITIVE_SHARE: f64 = 0.9;
const ONE_PRIMITIVE_LACK_OF_FIT: f64 = 3.0;

/// Split the region `faces` (face indices of `ctx.mesh`, one connected region) into parts that
/// each fit one primitive within the noise. Returns the parts (each connected, together every
/// face of the region; one part = the whole region when it is already one primitive), or an
/// empty vector when the region is not made of primitives (free-form: keep it whole, type it
/// "other") or cannot be analysed (too small, invalid face indices).
pub fn split_region(ctx: &SplitContext<'_>, faces: &[u32]) -> Vec<Vec<u32>> {
    let Some(region) = Region::build(ctx, faces) else {
        return Vec::new();
    };
    if region.len() < 2 * MIN_PART_FACES {
        return Vec::new();
    }
    let noise = Noise::new(ctx.noise_sigma, ctx.mean_edge);
    let all: Vec<u32> = (0..region.len() as u32).collect();
    if fit_members(&region, &all, &[], &noise)
        .is_some_and(|shape| fits_as_one(&region, &all, &shape, &noise))
    {
        return vec![region.faces.clone()];
    }
    let Some(proposed) = propose(&region, &noise) else {
        return Vec::new();
    };
    let mut shapes = proposed;
    let mut labels = assign(&region, &mut shapes, &noise);
    if merge_parts(&region, &mut labels, &mut shapes, &noise) {
        labels = assign(&region, &mut shapes, &noise);
    }
    let parts = connected_parts(&region, &mut labels);
    let structured =
        parts.iter().any(|p| lack_of_fit(&region, p, &shapes[labels[p[0] as usize]]) > LACK_OF_FIT);
    if structured || explained_share(&region, &labels, &shapes, &noise) < EXPLAINED_SHARE {
        return Vec::new();
    }
    let mut out: Vec<Vec<u32>> = parts
        .into_iter()
        .map(|part| part.into_iter().map(|f| region.faces[f as usize]).collect())
        .collect();
    out.iter_mut().for_each(|p: &mut Vec<u32>| p.sort_unstable());
    out.sort_by_key(|p| p[0]);
    out
}

/// True when `shape` explains `members` as one primitive: at least [`EXPLAINED_SHARE`] of
/// their area within the noise and residuals without spatial structure ([`lack_of_fit`]), at
/// the levels [`ONE_PRIMITIVE_SHARE`] and [`ONE_PRIMITIVE_LACK_OF_FIT`].
fn fits_as_one(region: &Region, members: &[u32], shape: &Shape, noise: &Noise) -> bool {
    let surface = Surface::new(shape);
    let total = region.total_area(members.iter().map(|&f| f as usize));
    let within = region.total_area(
        members
            .iter()
            .map(|&f| f as usize)
            .filter(|&f| Residual::of(region, f, &surface).within(noise)),
    );
    within >= ONE_PRIMITIVE_SHARE * total
        && lack_of_fit(region, members, shape) <= ONE_PRIMITIVE_LACK_OF_FIT
}

/// Merges adjacent parts whose union one primitive explains ([`fits_as_one`]), the pair
/// sharing most edges first, until no pair merges; the merged primitives are refitted and the
/// unused ones dropped (labels renumbered). Returns whether anything merged.
fn merge_parts(
    region: &Region,
    labels: &mut [usize],
    shapes: &mut Vec<Shape>,
    noise: &Noise,
) -> bool {
    let mut merged = false;
    'search: loop {
        for (a, b) in adjacent_pairs(region, labels, shapes.len()) {
            let union: Vec<u32> = (0..region.len() as u32)
                .filter(|&f| labels[f as usize] == a || labels[f as usize] == b)
                .collect();
            let Some(shape) = fit_members(region, &union, &[shapes[a], shapes[b]], noise) else {
                continue;
            };
            if fits_as_one(region, &union, &shape, noise) {
                union.iter().for_each(|&f| labels[f as usize] = a);
                shapes[a] = shape;
                merged = true;
                continue 'search;
            }
        }
        break;
    }
    if merged {
        let mut used: Vec<usize> = labels.to_vec();
        used.sort_unstable();
        used.dedup();
        *shapes = used.iter().map(|&l| shapes[l]).collect();
        labels.iter_mut().for_each(|l| *l = used.binary_search(l).unwrap_or(0));
    }
    merged
}

/// Pairs of labels (a < b) sharing face edges, most shared edges first.
fn adjacent_pairs(region: &Region, labels: &[usize], k: usize) -> Vec<(usize, usize)> {
    let mut shared = vec![0usize; k * k];
    for f in 0..region.len() {
        for &g in region.neighbors(f) {
            let (a, b) = (labels[f], labels[g as usize]);
            if a < b {
                shared[a * k + b] += 1;
            }
        }
    }
    let mut pairs: Vec<(usize, usize, usize)> =
        (0..k * k).filter(|&i| shared[i] > 0).map(|i| (shared[i], i / k, i % k)).collect();
    pairs.sort_by(|x, y| y.0.cmp(&x.0).then((x.1, x.2).cmp(&(y.1, y.2))));
    pairs.into_iter().map(|(_, a, b)| (a, b)).collect()
}

// ---- the region as a small graph ----------------------------------------------------------

/// The region's faces with local indices: geometry per face and the face adjacency restricted
/// to the region (compressed rows).
struct Region {
    /// Global face indices, ascending; local face `i` is `faces[i]`.
    faces: Vec<u32>,
    /// Local vertex indices of each face's corners.
    corners: Vec<[u32; 3]>,
    points: Vec<Vec3>,
    centroid: Vec<Vec3>,
    /// Unit face normal, or `None` for a degenerate face.
    normal: Vec<Option<Vec3>>,
    area: Vec<f64>,
    offsets: Vec<usize>,
    neighbors: Vec<u32>,
}

impl Region {
    fn build(ctx: &SplitContext<'_>, faces: &[u32]) -> Option<Region> {
        let mesh_faces = ctx.mesh.faces();
        let mut ids = faces.to_vec();
        ids.sort_unstable();
        ids.dedup();
        if ids.is_empty() || ids.iter().any(|&f| f as usize >= mesh_faces.len()) {
            return None;
        }
        if ctx.face_normals.len() != mesh_faces.len()
            || ctx.topology.face_neighbors.len() != mesh_faces.len()
        {
            return None;
        }
        let mut vertices: Vec<u32> = ids.iter().flat_map(|&f| mesh_faces[f as usize]).collect();
        vertices.sort_unstable();
        vertices.dedup();
        let local_vertex = |v: u32| vertices.binary_search(&v).unwrap_or(0) as u32;
        let corners: Vec<[u32; 3]> =
            ids.iter().map(|&f| mesh_faces[f as usize].map(local_vertex)).collect();
        let all = ctx.mesh.vertices();
        let points: Vec<Vec3> = vertices.iter().map(|&v| all[v as usize]).collect();
        let mut offsets = Vec::with_capacity(ids.len() + 1);
        let mut neighbors = Vec::new();
        offsets.push(0);
        for &f in &ids {
            for &g in ctx.topology.face_neighbors.row(f as usize) {
                if let Ok(local) = ids.binary_search(&g) {
                    neighbors.push(local as u32);
                }
            }
            offsets.push(neighbors.len());
        }
        let mut region = Region {
            faces: ids,
            corners,
            points,
            centroid: Vec::new(),
            normal: Vec::new(),
            area: Vec::new(),
            offsets,
            neighbors,
        };
        region.face_geometry(ctx.face_normals);
        Some(region)
    }

    fn face_geometry(&mut self, face_normals: &[Vec3]) {
        for (i, corners) in self.corners.iter().enumerate() {
            let [a, b, c] = corners.map(|v| self.points[v as usize]);
            self.centroid.push(scale(add(add(a, b), c), 1.0 / 3.0));
            self.area.push(0.5 * norm(cross(sub(b, a), sub(c, a))));
            let n = face_normals[self.faces[i] as usize];
            self.normal.push(n.iter().all(|x| x.is_finite()).then_some(n));
        }
    }

    fn len(&self) -> usize {
        self.faces.len()
    }

    #[inline]
    fn neighbors(&self, f: usize) -> &[u32] {
        &self.neighbors[self.offsets[f]..self.offsets[f + 1]]
    }

    /// Distinct vertices of `members`, strided to at most [`MAX_FIT_POINTS`].
    fn sample_points(&self, members: &[u32]) -> Vec<Vec3> {
        let mut vertices: Vec<u32> =
            members.iter().flat_map(|&f| self.corners[f as usize]).collect();
        vertices.sort_unstable();
        vertices.dedup();
        let stride = vertices.len().div_ceil(MAX_FIT_POINTS).max(1);
        vertices.iter().step_by(stride).map(|&v| self.points[v as usize]).collect()
    }

    /// Centroids and normals of `members` with a defined normal, strided likewise.
    fn sample_faces(&self, members: &[u32]) -> (Vec<Vec3>, Vec<Vec3>) {
        let usable: Vec<u32> =
            members.iter().copied().filter(|&f| self.normal[f as usize].is_some()).collect();
        let stride = usable.len().div_ceil(MAX_FIT_POINTS).max(1);
        usable
            .iter()
            .step_by(stride)
            .filter_map(|&f| Some((self.centroid[f as usize], self.normal[f as usize]?)))
            .unzip()
    }

    fn total_area(&self, members: impl Iterator<Item = usize>) -> f64 {
        members.map(|f| self.area[f]).sum()
    }
}

/// Breadth-first fill from `seeds` over faces that are `free` and `accepted`, in index order
/// per level (deterministic). Returns the faces reached, ascending.
fn flood(
    region: &Region,
    free: &[bool],
    seeds: &[u32],
    limit: usize,
    mut accepted: impl FnMut(usize) -> bool,
) -> Vec<u32> {
    let mut seen = vec![false; region.len()];
    let mut out: Vec<u32> = Vec::new();
    for &s in seeds {
        if free[s as usize] && !seen[s as usize] {
            seen[s as usize] = true;
            out.push(s);
        }
    }
    let mut head = 0;
    while head < out.len() && out.len() < limit {
        let f = out[head] as usize;
        head += 1;
        for &g in region.neighbors(f) {
            let g = g as usize;
            if !seen[g] && free[g] {
                seen[g] = true;
                if accepted(g) {
                    out.push(g as u32);
                }
            }
        }
    }
    out.truncate(limit);
    out.sort_unstable();
    out
}

// ---- noise model --------------------------------------------------------------------------

/// Tolerances derived from the measured vertex noise and the mean edge length.
struct Noise {
    /// Vertex noise along the normal, floored at 2% of an edge (noise-free meshes still have
    /// rounding and fitting error), mesh units.
    sigma: f64,
    /// Standard deviation of a face's mean corner distance: sigma / sqrt(3).
    face_sigma: f64,
    /// Standard deviation of one tilt component of a face normal, radians: for corners moved
    /// by sigma along the normal, the gradient of the linear interpolant on an equilateral
    /// triangle of side e has per-axis variance 2 sigma^2 / e^2.
    tilt: f64,
    distance_tolerance: f64,
    /// Squared sine of the largest normal angle within the noise.
    tilt_squared_tolerance: f64,
    /// Smallest length of a fit's size, mesh units.
    step: f64,
}

impl Noise {
    fn new(noise_sigma: f64, mean_edge: f64) -> Noise {
        let edge = if mean_edge.is_finite() && mean_edge > 0.0 { mean_edge } else { 1.0 };
        let floor = 0.02 * edge;
        let sigma = if noise_sigma.is_finite() { noise_sigma.max(floor) } else { floor };
        let face_sigma = sigma / 3f64.sqrt();
        let tilt = (2f64.sqrt() * sigma / edge).max(0.02);
        Noise {
            sigma,
            face_sigma,
            tilt,
            distance_tolerance: DISTANCE_SIGMAS * face_sigma,
            tilt_squared_tolerance: (TILT_SIGMAS * tilt)
                .clamp(8f64.to_radians(), 80f64.to_radians())
                .sin()
                .powi(2),
            step: 1e-3 * edge,
        }
    }
}

// ---- face residuals -------------------------------------------------------------------------

/// A primitive ready for evaluating distances and normals.
struct Surface {
    shape: Shape,
    prepared: Prepared,
}

impl Surface {
    fn new(shape: &Shape) -> Surface {
        Surface { shape: *shape, prepared: shape.prepared() }
    }

    /// Unit surface normal (up to sign) of the surface point nearest `p`: the gradient of the
    /// distance function, in closed form per type.
    fn normal(&self, p: Vec3) -> Option<Vec3> {
        let radial = |origin: Vec3, axis: Vec3| {
            let w = sub(p, origin);
            sub(w, scale(axis, dot(w, axis)))
        };
        match self.shape {
            Shape::Plane { normal, .. } => Some(normal),
            Shape::Sphere { center, .. } => normalized(sub(p, center)),
            Shape::Cylinder { axis, point, .. } => normalized(radial(point, axis)),
            Shape::Cone { apex, axis, half_angle } => {
                let u = normalized(radial(apex, axis))?;
                normalized(sub(scale(u, half_angle.cos()), scale(axis, half_angle.sin())))
            }
            Shape::Torus { center, axis, major_radius, .. } => {
                let u = normalized(radial(center, axis))?;
                normalized(sub(p, add(center, scale(u, major_radius))))
            }
        }
    }
}

/// A face against a primitive: mean signed distance of its corners, and the squared sine of
/// the angle between the face normal and the surface normal at the centroid (0 for degenerate
/// faces; the squared angle for small angles).
#[derive(Clone, Copy)]
struct Residual {
    distance: f64,
    tilt_squared: f64,
}

impl Residual {
    fn of(region: &Region, f: usize, surface: &Surface) -> Residual {
        let distance = region.corners[f]
            .iter()
            .map(|&v| surface.prepared.distance(region.points[v as usize]))
            .sum::<f64>()
            / 3.0;
        let tilt_squared = match (region.normal[f], surface.normal(region.centroid[f])) {
            (Some(n), Some(m)) => (1.0 - dot(m, n).powi(2)).max(0.0),
            _ => 0.0,
        };
        Residual { distance, tilt_squared }
    }

    fn within(&self, noise: &Noise) -> bool {
        self.distance.abs() <= noise.distance_tolerance
            && self.tilt_squared <= noise.tilt_squared_tolerance
    }

    /// Energy in squared noise units (distance: 1 degree of freedom, tilt: 2).
    fn energy(&self, noise: &Noise) -> f64 {
        let e = (self.distance / noise.face_sigma).powi(2) + self.tilt_squared / noise.tilt.powi(2);
        if e.is_finite() {
            e
        } else {
            f64::INFINITY
        }
    }
}

// ---- fitting a primitive to a set of faces --------------------------------------------------

/// The sampled points, face centroids and normals of a set of faces, and the fit settings.
struct FitData {
    points: Vec<Vec3>,
    centroids: Vec<Vec3>,
    normals: Vec<Vec3>,
    size: f64,
    options: FitOptions,
}

impl FitData {
    fn new(region: &Region, members: &[u32], noise: &Noise) -> Option<FitData> {
        let points = region.sample_points(members);
        if points.len() < 8 {
            return None;
        }
        let (centroids, normals) = region.sample_faces(members);
        let (size, options) = fit_size_and_options(&points, noise);
        Some(FitData { points, centroids, normals, size, options })
    }

    /// Best fit of one type from its closed-form starts and from `warm` shapes (of that type,
    /// or giving a torus its tube radius).
    fn fit(
        &self,
        kind: PrimitiveType,
        warm: &[Shape],
        fits: &[(PrimitiveType, Fit)],
    ) -> Option<Fit> {
        let mut starts = starts_of(kind, &self.points, &self.centroids, &self.normals, fits);
        starts.extend(warm.iter().copied().filter(|w| w.kind() == kind));
        if kind == PrimitiveType::Torus {
            starts.extend(
                warm.iter()
                    .filter_map(|w| tube_curvature(w, &self.centroids, &self.normals))
                    .filter_map(|k| init_torus(&self.centroids, &self.normals, k)),
            );
        }
        fit_best(&starts, &self.points, self.size, &self.options)
            .filter(|f| plausible(&f.shape, self.size))
    }
}

/// The primitive that explains `members` most simply: the five types fitted (simplest first,
/// stopping once one fits at the noise level), the simplest whose clipped residual sum is not
/// significantly above the best's (F test) chosen. `warm` shapes (previous fits) are extra
/// starts.
fn fit_members(region: &Region, members: &[u32], warm: &[Shape], noise: &Noise) -> Option<Shape> {
    let data = FitData::new(region, members, noise)?;
    let mut fits: Vec<(PrimitiveType, Fit)> = Vec::with_capacity(5);
    for kind in PrimitiveType::FITTED {
        if let Some(fit) = data.fit(kind, warm, &fits) {
            let done = fit.robust_scale <= 1.2 * noise.sigma;
            fits.push((kind, fit));
            if done {
                break;
            }
        }
    }
    select(&fits, &data.points, noise)
}

/// Closed-form starts of one type; tori take their tube radius from the sphere and cylinder
/// fits already made (the tube curvature is the larger principal curvature there).
fn starts_of(
    kind: PrimitiveType,
    points: &[Vec3],
    centroids: &[Vec3],
    normals: &[Vec3],
    fits: &[(PrimitiveType, Fit)],
) -> Vec<Shape> {
    match kind {
        PrimitiveType::Plane => init_plane(points).into_iter().collect(),
        PrimitiveType::Sphere => init_sphere(points).into_iter().collect(),
        PrimitiveType::Cylinder => init_cylinder(centroids, normals, None),
        PrimitiveType::Cone => init_cone(centroids, normals).into_iter().collect(),
        PrimitiveType::Torus => fits
            .iter()
            .filter_map(|(_, fit)| tube_curvature(&fit.shape, centroids, normals))
            .filter_map(|k| init_torus(centroids, normals, k))
            .collect(),
        PrimitiveType::Other => Vec::new(),
    }
}

/// Signed curvature across a sphere or cylinder fit (positive where the normals point away
/// from its centre or axis: convex).
fn tube_curvature(shape: &Shape, centroids: &[Vec3], normals: &[Vec3]) -> Option<f64> {
    let (radius, outward) = match *shape {
        Shape::Sphere { center, radius } => {
            let side: f64 =
                centroids.iter().zip(normals).map(|(&p, &n)| dot(sub(p, center), n)).sum();
            (radius, side)
        }
        Shape::Cylinder { axis, point, radius } => {
            let side: f64 = centroids
                .iter()
                .zip(normals)
                .map(|(&p, &n)| {
                    let w = sub(p, point);
                    dot(sub(w, scale(axis, dot(w, axis))), n)
                })
                .sum();
            (radius, side)
        }
        _ => return None,
    };
    (radius > 0.0 && radius.is_finite()).then(|| outward.signum() / radius)
}

/// False for fits that degenerate into another type or into noise (radii beyond 1000 region
/// sizes are planes or cylinders; a torus tube wider than its ring is a sphere-like spindle).
fn plausible(shape: &Shape, size: f64) -> bool {
    let limit = 1e3 * size;
    match *shape {
        Shape::Plane { .. } => true,
        Shape::Sphere { radius, .. } | Shape::Cylinder { radius, .. } => radius < limit,
        Shape::Cone { half_angle, .. } => half_angle > 1e-3 && half_angle < 1.56,
        Shape::Torus { major_radius, minor_radius, .. } => {
            major_radius < limit && minor_radius < limit && minor_radius < major_radius
        }
    }
}

/// Simplest type whose clipped residual sum is within an F test of the best fit's, with the
/// noise variance as a floor of the residual variance (a simpler type is kept unless the data
/// show it is worse than the noise allows).
fn select(fits: &[(PrimitiveType, Fit)], points: &[Vec3], noise: &Noise) -> Option<Shape> {
    let best = fits.iter().min_by(|a, b| a.1.robust_scale.total_cmp(&b.1.robust_scale))?;
    let clip = 3.0 * best.1.robust_scale.max(noise.sigma);
    let rss = |shape: &Shape| -> f64 {
        let s = shape.prepared();
        points.iter().map(|&p| s.distance(p).powi(2).min(clip * clip)).sum()
    };
    let n = points.len() as f64;
    let best_rss = rss(&best.1.shape);
    let dof = (n - best.0.parameter_count() as f64).max(1.0);
    let variance = (best_rss / dof).max(noise.sigma * noise.sigma);
    fits.iter()
        .find(|(kind, fit)| {
            let extra = (best.0.parameter_count() as f64 - kind.parameter_count() as f64).max(1.0);
            (rss(&fit.shape) - best_rss).max(0.0) / extra / variance <= F_CRITICAL
        })
        .map(|(_, fit)| fit.shape)
}

// ---- 1. proposals ---------------------------------------------------------------------------

/// A primitive proposed by growing a seed, with the faces it explains.
struct Proposal {
    shape: Shape,
    faces: Vec<u32>,
    area: f64,
}

/// Primitives proposed one after another: the largest grown part, then the same on the faces
/// left, until under 2% of the area is left or nothing of [`MIN_PART_FACES`] grows any more.
/// `None` when [`MAX_PARTS`] primitives leave more than [`1 - EXPLAINED_SHARE`](EXPLAINED_SHARE)
/// of the area unexplained: the region is not made of a few primitives (free-form).
fn propose(region: &Region, noise: &Noise) -> Option<Vec<Shape>> {
    let total = region.total_area(0..region.len());
    let mut free = vec![true; region.len()];
    let mut shapes = Vec::new();
    loop {
        let left = region.total_area((0..region.len()).filter(|&f| free[f]));
        if left <= 0.02 * total {
            break;
        }
        if shapes.len() == MAX_PARTS {
            return (left <= (1.0 - EXPLAINED_SHARE) * total).then_some(shapes);
        }
        let Some(best) = best_proposal(region, &free, noise) else {
            break;
        };
        for &f in &best.faces {
            free[f as usize] = false;
        }
        shapes.push(best.shape);
    }
    (!shapes.is_empty()).then_some(shapes)
}

/// The largest part grown from the best-scored seeds.
fn best_proposal(region: &Region, free: &[bool], noise: &Noise) -> Option<Proposal> {
    let seeds = seed_patches(region, free);
    let free_area = region.total_area((0..region.len()).filter(|&f| free[f]));
    let mut best: Option<Proposal> = None;
    // A seed inside a part already grown this round would grow the same part again.
    let mut covered = vec![false; region.len()];
    let mut tried = 0;
    for (seed, patch) in seeds {
        if tried == SEEDS_GROWN {
            break;
        }
        if covered[seed as usize] {
            continue;
        }
        tried += 1;
        let Some(grown) = grow(region, free, patch, noise) else {
            continue;
        };
        grown.faces.iter().for_each(|&f| covered[f as usize] = true);
        if best.as_ref().map_or(true, |b| grown.area > b.area) {
            let dominant = grown.area >= 0.5 * free_area;
            best = Some(grown);
            if dominant {
                break; // no other seed can grow larger than the rest
            }
        }
    }
    best.filter(|p| p.faces.len() >= MIN_PART_FACES)
}

/// Seed patches over the free faces (every k-th free face whose neighbours are all free, its
/// [`SEED_PATCH_FACES`] nearest free faces), best local fit first: the smaller residual RMS of
/// a closed-form plane and sphere (a smooth patch of any primitive is nearly a quadric;
/// patches across a boundary fit neither).
fn seed_patches(region: &Region, free: &[bool]) -> Vec<(u32, Vec<u32>)> {
    let inner: Vec<u32> = (0..region.len() as u32)
        .filter(|&f| {
            free[f as usize] && region.neighbors(f as usize).iter().all(|&g| free[g as usize])
        })
        .collect();
    let pool: Vec<u32> = if inner.is_empty() {
        (0..region.len() as u32).filter(|&f| free[f as usize]).collect()
    } else {
        inner
    };
    let stride = pool.len().div_ceil(SEED_CANDIDATES).max(1);
    let mut scored: Vec<(f64, u32, Vec<u32>)> = Vec::new();
    for &f in pool.iter().step_by(stride) {
        let patch = flood(region, free, &[f], SEED_PATCH_FACES, |_| true);
        if patch.len() < SEED_PATCH_FACES / 2 {
            continue;
        }
        let points = region.sample_points(&patch);
        let rms = |shape: Option<Shape>| {
            shape.map_or(f64::INFINITY, |s| {
                let s = s.prepared();
                let sum: f64 = points.iter().map(|&p| s.distance(p).powi(2)).sum();
                (sum / points.len() as f64).sqrt()
            })
        };
        let score = rms(init_plane(&points)).min(rms(init_sphere(&points)));
        if score.is_finite() {
            scored.push((score, f, patch));
        }
    }
    scored.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    scored.into_iter().map(|(_, seed, patch)| (seed, patch)).collect()
}

/// Grows `patch` over the free faces within the noise of its refitted primitive until the
/// part stops growing; then tries the more complex types fitted to the part (a strip of a
/// torus fits a cylinder within the noise, but only the torus reaches the rest of it) and
/// keeps growing with one whose consensus is clearly larger (Efficient RANSAC's criterion).
fn grow(region: &Region, free: &[bool], patch: Vec<u32>, noise: &Noise) -> Option<Proposal> {
    let shape = fit_members(region, &patch, &[], noise)?;
    let (mut members, mut shape) = grow_with(region, free, patch, shape, noise)?;
    for _ in 0..UPGRADES {
        let Some((upgraded, larger)) = upgrade(region, free, &members, &shape, noise) else {
            break;
        };
        match grow_with(region, free, larger, upgraded, noise) {
            Some((m, s)) if m.len() > members.len() => (members, shape) = (m, s),
            _ => break,
        }
    }
    let area = region.total_area(members.iter().map(|&f| f as usize));
    Some(Proposal { shape, faces: members, area })
}

/// `members` and the free faces within the noise of `shape` connected to them (only faces
/// outside `members` are tested: the part grows, the assignment later moves faces that fit
/// another primitive better).
fn consensus(
    region: &Region,
    free: &[bool],
    members: &[u32],
    shape: &Shape,
    noise: &Noise,
) -> Vec<u32> {
    let surface = Surface::new(shape);
    let within = |f: usize| Residual::of(region, f, &surface).within(noise);
    flood(region, free, members, usize::MAX, within)
}

/// Growth passes with refits of the same type until the part grows by under 2%.
fn grow_with(
    region: &Region,
    free: &[bool],
    mut members: Vec<u32>,
    mut shape: Shape,
    noise: &Noise,
) -> Option<(Vec<u32>, Shape)> {
    for _ in 0..GROWTH_ROUNDS {
        let grown = consensus(region, free, &members, &shape, noise);
        if grown.len() < SEED_PATCH_FACES / 2 {
            return None;
        }
        let stable = grown.len() <= members.len() + members.len() / 50;
        members = grown;
        shape = refit_same_type(region, &members, shape, noise);
        if stable {
            break;
        }
    }
    Some((members, shape))
}

/// The more complex type (fitted to `members`) whose consensus is largest, if it exceeds the
/// part by [`UPGRADE_GAIN`].
fn upgrade(
    region: &Region,
    free: &[bool],
    members: &[u32],
    shape: &Shape,
    noise: &Noise,
) -> Option<(Shape, Vec<u32>)> {
    let data = FitData::new(region, members, noise)?;
    let simplest = shape.kind().parameter_count();
    let mut fits: Vec<(PrimitiveType, Fit)> = Vec::new();
    let mut best: Option<(Shape, Vec<u32>)> = None;
    for kind in PrimitiveType::FITTED.into_iter().filter(|k| k.parameter_count() > simplest) {
        let Some(fit) = data.fit(kind, &[*shape], &fits) else {
            continue;
        };
        fits.push((kind, fit));
        let reached = consensus(region, free, members, &fit.shape, noise);
        if best.as_ref().map_or(true, |(_, b)| reached.len() > b.len()) {
            best = Some((fit.shape, reached));
        }
    }
    let wanted = (members.len() as f64 * UPGRADE_GAIN) as usize;
    best.filter(|(_, reached)| reached.len() > wanted)
}

// ---- 2. assignment ----------------------------------------------------------------------------

/// Faces assigned to the primitives (least energy plus smoothness), primitives refitted on
/// their faces, twice. Returns the label (index into `shapes`) of every face.
fn assign(region: &Region, shapes: &mut [Shape], noise: &Noise) -> Vec<usize> {
    let mut labels = vec![0usize; region.len()];
    for round in 0..ASSIGN_ROUNDS {
        let energy = energies(region, shapes, noise);
        labels = smooth(region, &energy, shapes.len());
        if round + 1 == ASSIGN_ROUNDS {
            break;
        }
        for (k, shape) in shapes.iter_mut().enumerate() {
            let members: Vec<u32> =
                (0..region.len() as u32).filter(|&f| labels[f as usize] == k).collect();
            if members.len() >= SEED_PATCH_FACES {
                *shape = refit_same_type(region, &members, *shape, noise);
            }
        }
    }
    labels
}

/// Energy of every face under every primitive, row-major (face, primitive).
fn energies(region: &Region, shapes: &[Shape], noise: &Noise) -> Vec<f64> {
    let surfaces: Vec<Surface> = shapes.iter().map(Surface::new).collect();
    let mut energy = Vec::with_capacity(region.len() * shapes.len());
    for f in 0..region.len() {
        energy.extend(surfaces.iter().map(|s| Residual::of(region, f, s).energy(noise)));
    }
    energy
}

/// Least-energy labels, then iterated conditional modes with a Potts smoothness term (each
/// face in index order takes the label minimising its energy plus [`SMOOTHNESS`] per
/// neighbour labelled otherwise).
fn smooth(region: &Region, energy: &[f64], k: usize) -> Vec<usize> {
    let argmin = |costs: &mut dyn Iterator<Item = (usize, f64)>| {
        costs.fold((0usize, f64::INFINITY), |best, (l, c)| if c < best.1 { (l, c) } else { best }).0
    };
    let mut labels: Vec<usize> = (0..region.len())
        .map(|f| argmin(&mut energy[f * k..(f + 1) * k].iter().copied().enumerate()))
        .collect();
    for _ in 0..ICM_SWEEPS {
        let mut changed = false;
        for f in 0..region.len() {
            let neighbours = region.neighbors(f);
            let cost = |l: usize| {
                let others = neighbours.iter().filter(|&&g| labels[g as usize] != l).count();
                energy[f * k + l] + SMOOTHNESS * others as f64
            };
            let best = argmin(&mut (0..k).map(|l| (l, cost(l))));
            if best != labels[f] {
                labels[f] = best;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    labels
}

/// Robust refit of `shape` on `members`, keeping its type (falls back to `shape`).
fn refit_same_type(region: &Region, members: &[u32], shape: Shape, noise: &Noise) -> Shape {
    let points = region.sample_points(members);
    let (size, options) = fit_size_and_options(&points, noise);
    refine(shape, &points, size, &options).map_or(shape, |f| f.shape)
}

/// The size of a point set (twice its RMS spread, at least the noise step) and the light
/// robust fit the split uses while it grows parts (2 robust rounds, 12 iterations).
fn fit_size_and_options(points: &[Vec3], noise: &Noise) -> (f64, FitOptions) {
    let (_, spread, _) = principal_axes(points);
    let size = 2.0 * (spread[0] + spread[1] + spread[2]).sqrt().max(noise.step);
    let options = FitOptions {
        robust_rounds: 2,
        max_iterations: 12,
        scale_floor: 1e-9 * size,
        ..FitOptions::default()
    };
    (size, options)
}

// ---- 3. clean-up and 4. verdict ----------------------------------------------------------------

/// Connected components of equal labels; components under [`MIN_PART_FACES`] take the label
/// of the neighbouring component they share most edges with (a few passes). Returns the
/// components as local face lists; `labels` is updated.
fn connected_parts(region: &Region, labels: &mut [usize]) -> Vec<Vec<u32>> {
    for _ in 0..4 {
        let (component, parts) = components(region, labels);
        let mut changed = false;
        for part in parts.iter().filter(|p| p.len() < MIN_PART_FACES) {
            if let Some(label) = dominant_neighbour_label(region, part, &component, labels) {
                part.iter().for_each(|&f| labels[f as usize] = label);
                changed = true;
            }
        }
        if !changed {
            return parts;
        }
    }
    components(region, labels).1
}

/// Component id per face and the components (faces ascending, components by first face).
fn components(region: &Region, labels: &[usize]) -> (Vec<usize>, Vec<Vec<u32>>) {
    let mut component = vec![usize::MAX; region.len()];
    let mut parts: Vec<Vec<u32>> = Vec::new();
    let everywhere = vec![true; region.len()];
    for start in 0..region.len() {
        if component[start] != usize::MAX {
            continue;
        }
        let label = labels[start];
        let part = flood(region, &everywhere, &[start as u32], usize::MAX, |g| {
            labels[g] == label && component[g] == usize::MAX
        });
        for &f in &part {
            component[f as usize] = parts.len();
        }
        parts.push(part);
    }
    (component, parts)
}

/// Label of the other component sharing most edges with `part` (ties: smaller label).
fn dominant_neighbour_label(
    region: &Region,
    part: &[u32],
    component: &[usize],
    labels: &[usize],
) -> Option<usize> {
    let own = component[part[0] as usize];
    let mut counts: Vec<(usize, usize)> = Vec::new();
    for &f in part {
        for &g in region.neighbors(f as usize) {
            if component[g as usize] != own {
                let label = labels[g as usize];
                match counts.iter_mut().find(|(l, _)| *l == label) {
                    Some(entry) => entry.1 += 1,
                    None => counts.push((label, 1)),
                }
            }
        }
    }
    counts.into_iter().max_by(|a, b| a.1.cmp(&b.1).then(b.0.cmp(&a.0))).map(|(l, _)| l)
}

/// Lack-of-fit ratio of `part` against `shape` (one-way analysis of variance of the vertex
/// residuals over patches of about [`LACK_OF_FIT_PATCH_FACES`] faces): the variance of the
/// patch means, scaled by the patch sizes, over the variance within the patches. About 1 when
/// the residuals are noise; a primitive fitted to a free-form surface within the noise leaves
/// smooth, spatially coherent residuals that survive the patch averaging, so the ratio grows
/// with the patch size. Independent of the noise level given. 0 for parts too small to test.
fn lack_of_fit(region: &Region, part: &[u32], shape: &Shape) -> f64 {
    let prepared = shape.prepared();
    let mut in_part = vec![false; region.len()];
    part.iter().for_each(|&f| in_part[f as usize] = true);
    let mut vertex_seen = vec![false; region.points.len()];
    let mut patch_sums: Vec<(f64, f64, f64)> = Vec::new(); // (count, sum, sum of squares)
    for &start in part {
        if !in_part[start as usize] {
            continue;
        }
        let patch = flood(region, &in_part, &[start], LACK_OF_FIT_PATCH_FACES, |_| true);
        let mut sums = (0.0, 0.0, 0.0);
        for &f in &patch {
            in_part[f as usize] = false;
            for &v in &region.corners[f as usize] {
                if !std::mem::replace(&mut vertex_seen[v as usize], true) {
                    let d = prepared.distance(region.points[v as usize]);
                    sums = (sums.0 + 1.0, sums.1 + d, sums.2 + d * d);
                }
            }
        }
        if sums.0 >= 2.0 {
            patch_sums.push(sums);
        }
    }
    let patches = patch_sums.len() as f64;
    let count: f64 = patch_sums.iter().map(|s| s.0).sum();
    if patches < 4.0 || count <= patches {
        return 0.0;
    }
    let mean = patch_sums.iter().map(|s| s.1).sum::<f64>() / count;
    let between: f64 = patch_sums.iter().map(|s| s.0 * (s.1 / s.0 - mean).powi(2)).sum();
    let within: f64 = patch_sums.iter().map(|s| s.2 - s.1 * s.1 / s.0).sum();
    let ratio = (between / (patches - 1.0)) / (within / (count - patches)).max(f64::MIN_POSITIVE);
    if ratio.is_finite() {
        ratio
    } else {
        0.0
    }
}

/// Share of the region's area whose faces lie within the noise of their part's primitive.
fn explained_share(region: &Region, labels: &[usize], shapes: &[Shape], noise: &Noise) -> f64 {
    let surfaces: Vec<Surface> = shapes.iter().map(Surface::new).collect();
    let total = region.total_area(0..region.len());
    let explained = region.total_area(
        (0..region.len()).filter(|&f| Residual::of(region, f, &surfaces[labels[f]]).within(noise)),
    );
    if total > 0.0 {
        explained / total
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::normals::face_normals;

    /// Deterministic standard normal samples (splitmix64 + Box-Muller).
    struct Gaussian(u64);

    impl Gaussian {
        fn uniform(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        }
        fn sample(&mut self) -> f64 {
            let u = self.uniform().max(1e-300);
            (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * self.uniform()).cos()
        }
    }

    /// A grid surface `surface(u, v) -> (point, unit normal)` over `nu x nv` unit steps, each
    /// vertex moved along its normal by Gaussian noise of `noise` (mesh edges are ~1).
    /// Returns the mesh and the (u, v) centre of every face.
    fn grid_mesh(
        nu: usize,
        nv: usize,
        noise: f64,
        seed: u64,
        surface: impl Fn(f64, f64) -> (Vec3, Vec3),
    ) -> (Mesh, Vec<[f64; 2]>) {
        let mut rng = Gaussian(seed);
        let mut vertices = Vec::new();
        for j in 0..=nv {
            for i in 0..=nu {
                let (p, n) = surface(i as f64, j as f64);
                vertices.push(add(p, scale(n, noise * rng.sample())));
            }
        }
        let index = |i: usize, j: usize| (j * (nu + 1) + i) as u32;
        let mut faces = Vec::new();
        let mut centres = Vec::new();
        for j in 0..nv {
            for i in 0..nu {
                let (a, b, c, d) =
                    (index(i, j), index(i + 1, j), index(i + 1, j + 1), index(i, j + 1));
                faces.push([a, b, c]);
                faces.push([a, c, d]);
                centres.push([i as f64 + 2.0 / 3.0, j as f64 + 1.0 / 3.0]);
                centres.push([i as f64 + 1.0 / 3.0, j as f64 + 2.0 / 3.0]);
            }
        }
        (Mesh::new(vertices, faces).expect("valid grid mesh"), centres)
    }

    fn split_all(mesh: &Mesh, noise: f64) -> Vec<Vec<u32>> {
        let topology = Topology::build(mesh);
        let normals = face_normals(mesh);
        let ctx = SplitContext {
            mesh,
            topology: &topology,
            face_normals: &normals,
            noise_sigma: noise * topology.mean_edge_length,
            mean_edge: topology.mean_edge_length,
        };
        let faces: Vec<u32> = (0..mesh.face_count() as u32).collect();
        split_region(&ctx, &faces)
    }

    /// Plane z = 0 for u < PLANE, then a concave quarter-cylinder fillet of radius FILLET
    /// tangent to it (u is arc length), extruded along y.
    const PLANE: f64 = 20.0;
    const FILLET: f64 = 8.0;

    fn fillet(noise: f64, seed: u64) -> (Mesh, Vec<[f64; 2]>) {
        let arc = (FILLET * std::f64::consts::FRAC_PI_2).round() as usize;
        grid_mesh(PLANE as usize + arc, 24, noise, seed, |u, v| {
            let s = u - PLANE;
            if s <= 0.0 {
                ([s, v, 0.0], [0.0, 0.0, 1.0])
            } else {
                let t = s / FILLET;
                ([FILLET * t.sin(), v, FILLET * (1.0 - t.cos())], [-t.sin(), 0.0, t.cos()])
            }
        })
    }

    #[test]
    fn plane_and_tangent_fillet_split_at_the_true_boundary() {
        let (mesh, centres) = fillet(0.15, 7);
        let parts = split_all(&mesh, 0.15);
        assert_eq!(
            parts.len(),
            2,
            "parts of sizes {:?}",
            parts.iter().map(Vec::len).collect::<Vec<_>>()
        );
        // Name each part by the side of the boundary most of its faces lie on.
        let on_plane = |f: u32| centres[f as usize][0] < PLANE;
        let mut misplaced: Vec<u32> = Vec::new();
        for part in &parts {
            let plane_side = part.iter().filter(|&&f| on_plane(f)).count() * 2 > part.len();
            misplaced.extend(part.iter().filter(|&&f| on_plane(f) != plane_side));
        }
        // Within two columns of faces of the tangent line, and at most two columns' worth.
        let worst =
            misplaced.iter().map(|&f| (centres[f as usize][0] - PLANE).abs()).fold(0.0, f64::max);
        assert!(worst < 2.0, "a face {worst:.2} edges from the boundary is misplaced");
        assert!(misplaced.len() <= 2 * 2 * 24, "{} faces misplaced", misplaced.len());
    }

    #[test]
    fn a_noisy_cylinder_is_not_split() {
        let radius = 8.0;
        let (mesh, _) = grid_mesh(25, 24, 0.15, 11, |u, v| {
            let t = u / radius;
            ([radius * t.cos(), radius * t.sin(), v], [t.cos(), t.sin(), 0.0])
        });
        let parts = split_all(&mesh, 0.15);
        assert!(parts.len() <= 1, "split into {} parts", parts.len());
        if let Some(part) = parts.first() {
            assert_eq!(part.len(), mesh.face_count());
        }
    }

    #[test]
    fn a_free_form_bump_is_left_whole() {
        // Two anisotropic Gaussian bumps: no primitive explains the whole, small ones would.
        let height = |x: f64, y: f64| {
            4.0 * (-((x - 12.0).powi(2) / 50.0 + (y - 12.0).powi(2) / 18.0)).exp()
                + 2.5 * (-((x - 26.0).powi(2) + (y - 18.0).powi(2)) / 32.0).exp()
        };
        let (mesh, _) = grid_mesh(40, 30, 0.15, 13, |x, y| {
            let h = 1e-5;
            let gx = (height(x + h, y) - height(x - h, y)) / (2.0 * h);
            let gy = (height(x, y + h) - height(x, y - h)) / (2.0 * h);
            let n = normalized([-gx, -gy, 1.0]).unwrap();
            ([x, y, height(x, y)], n)
        });
        let parts = split_all(&mesh, 0.15);
        assert!(parts.is_empty(), "free-form split into {} parts", parts.len());
    }

    #[test]
    fn the_split_is_deterministic() {
        let (mesh, _) = fillet(0.15, 21);
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| split_all(&mesh, 0.15))
        };
        let once = run(1);
        assert!(!once.is_empty());
        assert_eq!(once, run(3));
        // The order of the input faces does not matter either.
        let topology = Topology::build(&mesh);
        let normals = face_normals(&mesh);
        let ctx = SplitContext {
            mesh: &mesh,
            topology: &topology,
            face_normals: &normals,
            noise_sigma: 0.15 * topology.mean_edge_length,
            mean_edge: topology.mean_edge_length,
        };
        let reversed: Vec<u32> = (0..mesh.face_count() as u32).rev().collect();
        assert_eq!(once, split_region(&ctx, &reversed));
    }

    #[test]
    fn bad_input_gives_no_split() {
        let (mesh, _) = fillet(0.0, 1);
        let topology = Topology::build(&mesh);
        let normals = face_normals(&mesh);
        let ctx = SplitContext {
            mesh: &mesh,
            topology: &topology,
            face_normals: &normals,
            noise_sigma: f64::NAN,
            mean_edge: topology.mean_edge_length,
        };
        assert!(split_region(&ctx, &[]).is_empty());
        assert!(split_region(&ctx, &[0, 1, u32::MAX]).is_empty());
        assert!(split_region(&ctx, &[0, 1, 2]).is_empty());
    }
}
