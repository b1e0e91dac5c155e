//! Load-time repair: weld exactly coincident vertices, drop degenerate and duplicate faces and
//! unreferenced vertices, make face orientation consistent per connected component (outward
//! where the component is closed). Everything done is counted in [`RepairReport`].
//!
//! The steps run in this order, each on the output of the previous one:
//!
//! 1. **weld** (optional): vertices with bit-identical coordinates (`-0.0 == 0.0`) are merged
//!    into their first occurrence; the first occurrences keep their relative order. With a
//!    [`RepairOptions::weld_tolerance`], vertices closer than that share of the bounding-box
//!    diagonal are then merged too (grid hashing, in input order, so the result is
//!    deterministic).
//! 2. **degenerate faces**: a face with a repeated vertex, or whose cross product of edge vectors
//!    is exactly zero in floating point (collinear or coincident corners, no normal can be
//!    computed), is dropped. Thin but non-zero slivers are kept: dropping them would need a
//!    tolerance and would open holes.
//! 3. **duplicate faces**: a face with the same vertex set as an earlier face, in any order or
//!    orientation, is dropped; the first one is kept.
//! 4. **unreferenced vertices** are dropped; the others keep their order.
//! 5. **orientation** (optional): see [`RepairOptions::orient`].
//!
//! A mesh that needs no repair comes back unchanged: same vertices in the same order, same faces.
//! All steps are sequential or use order-independent parallel sorts and per-face parallel
//! passes, so the result does not depend on the number of threads.
//!
//! Orientation needs the faces across every edge, which the mesh's [`Topology`] holds: it is
//! built once here and handed on with the repaired mesh ([`Repaired::topology`]), since
//! flipping a face (swapping two corners) changes none of its tables.

use rayon::prelude::*;

use crate::cancel;
use crate::error::{Error, Result};
use crate::mesh::Mesh;
use crate::topology::Topology;
use crate::union_find::UnionFind;
use crate::vec3;
use crate::weld;
use crate::Vec3;

/// Which repairs to run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RepairOptions {
    /// Merge vertices with bit-identical coordinates (STL is a triangle soup).
    pub weld: bool,
    /// With `weld`, also merge vertices closer than this share of the bounding-box diagonal
    /// (0: bit-identical only). Each vertex goes, in input order, to the lowest-index earlier
    /// kept vertex within the distance, or is kept itself: clusters cannot chain further than
    /// the tolerance from their first vertex.
    pub weld_tolerance: f64,
    /// Make orientation consistent per component, outward on closed ones.
    ///
    /// Faces are connected through shared edges. Orientation is propagated breadth first from
    /// the lowest face index through manifold edges (exactly two faces); faces on one edge must
    /// traverse it in opposite directions. A closed orientable component (no boundary and no
    /// non-manifold edge) is then turned outward (positive signed volume). Any other group of
    /// faces reached by one propagation keeps the orientation of the majority of its input
    /// faces (ties keep the lowest face as it was): an open surface has no inside, so the
    /// input is the best guess of what the author meant.
    ///
    /// When `false`, the topology counts of the report (`components` to `non_manifold_edges`)
    /// are not computed and stay 0.
    pub orient: bool,
}

impl Default for RepairOptions {
    fn default() -> Self {
        RepairOptions { weld: true, weld_tolerance: 0.0, orient: true }
    }
}

/// What repair did and what it found.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RepairReport {
    /// Vertices merged into another, bit-identical or within the tolerance.
    pub welded_vertices: usize,
    /// Of `welded_vertices`, those merged within the tolerance but not bit-identical.
    pub near_welded_vertices: usize,
    pub degenerate_faces: usize,
    pub duplicate_faces: usize,
    pub unreferenced_vertices: usize,
    pub flipped_faces: usize,
    pub components: usize,
    pub closed_components: usize,
    /// Components whose orientation could not be made consistent (e.g. Moebius strips).
    pub non_orientable_components: usize,
    pub boundary_edges: usize,
    pub non_manifold_edges: usize,
}

/// A repaired mesh with the maps back to the input.
#[derive(Debug, Clone)]
pub struct Repaired {
    pub mesh: Mesh,
    pub report: RepairReport,
    /// For each input vertex, its index in the repaired mesh (`u32::MAX` if dropped).
    pub vertex_map: Vec<u32>,
    /// For each repaired face, the index of the input face it came from.
    pub face_origin: Vec<u32>,
    /// The repaired mesh's topology, built for the orientation (`None` without
    /// [`RepairOptions::orient`]): the same as `Topology::build(&repaired.mesh)`.
    pub topology: Option<Topology>,
}

/// Marks "no index" in index arrays.
const NONE: u32 = u32::MAX;

/// Repair a mesh given as raw arrays (indices already validated by [`Mesh::new`]).
///
/// Errors: [`Error::EmptyMesh`] if no face survives (all degenerate);
/// [`Error::MeshTooLarge`] if the mesh has more vertices or faces than `u32` can index;
/// [`Error::InvalidParameter`] if the weld tolerance is negative or not finite;
/// [`Error::Cancelled`] after [`crate::cancel::request`].
pub fn repair(mesh: Mesh, options: RepairOptions) -> Result<Repaired> {
    check_index_capacity(&mesh)?;
    check_weld_tolerance(options.weld_tolerance)?;
    let mut report = RepairReport::default();
    let (input_vertices, mut faces) = mesh.into_parts();
    let input_vertex_count = input_vertices.len();

    let (welded_vertices, weld_map) =
        if options.weld && weld::proved_apart(&input_vertices, &faces, options.weld_tolerance)? {
            let identity = (0..input_vertex_count as u32).collect();
            (input_vertices, identity)
        } else if options.weld {
            let (exact, exact_map) = weld::exact(input_vertices)?;
            let exact_count = exact.len();
            let (near, near_map) = weld::within(exact, options.weld_tolerance)?;
            report.near_welded_vertices = exact_count - near.len();
            (near, exact_map.iter().map(|&v| near_map[v as usize]).collect())
        } else {
            (input_vertices, (0..input_vertex_count as u32).collect::<Vec<u32>>())
        };
    report.welded_vertices = input_vertex_count - welded_vertices.len();

    for face in &mut faces {
        *face = face.map(|v| weld_map[v as usize]);
    }
    let mut face_origin: Vec<u32> = (0..faces.len() as u32).collect();
    report.degenerate_faces = drop_degenerate_faces(&welded_vertices, &mut faces, &mut face_origin);
    cancel::check()?;
    report.duplicate_faces =
        drop_duplicate_faces(&mut faces, &mut face_origin, welded_vertices.len());
    cancel::check()?;
    if faces.is_empty() {
        return Err(Error::EmptyMesh);
    }

    let mut vertices = welded_vertices;
    let welded_vertex_count = vertices.len();
    let compaction_map = drop_unreferenced_vertices(&mut vertices, &mut faces);
    report.unreferenced_vertices = welded_vertex_count - vertices.len();
    let vertex_map = weld_map.iter().map(|&welded| compaction_map[welded as usize]).collect();

    let mut mesh = Mesh::new(vertices, faces)?;
    let topology = if options.orient { Some(orient(&mut mesh, &mut report)?) } else { None };
    Ok(Repaired { mesh, report, vertex_map, face_origin, topology })
}

/// The maps are `u32` with `u32::MAX` reserved for "dropped".
fn check_index_capacity(mesh: &Mesh) -> Result<()> {
    let limit = NONE as usize;
    if mesh.vertex_count() >= limit || mesh.face_count() >= limit {
        return Err(Error::MeshTooLarge {
            vertices: mesh.vertex_count(),
            faces: mesh.face_count(),
            limit: limit as u64,
        });
    }
    Ok(())
}

fn check_weld_tolerance(tolerance: f64) -> Result<()> {
    if !(tolerance.is_finite() && tolerance >= 0.0) {
        return Err(Error::InvalidParameter(format!(
            "weld tolerance must be a finite share of the bounding-box diagonal >= 0, got {tolerance}"
        )));
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Degenerate, duplicate faces and unreferenced vertices
// ---------------------------------------------------------------------------------------------

/// Keep the faces (and their origins) for which `keep(position, face)` holds, in order.
/// Returns how many were dropped.
fn retain_faces(
    faces: &mut Vec<[u32; 3]>,
    face_origin: &mut Vec<u32>,
    mut keep: impl FnMut(usize, [u32; 3]) -> bool,
) -> usize {
    let mut kept = 0;
    for position in 0..faces.len() {
        if keep(position, faces[position]) {
            faces[kept] = faces[position];
            face_origin[kept] = face_origin[position];
            kept += 1;
        }
    }
    let dropped = faces.len() - kept;
    faces.truncate(kept);
    face_origin.truncate(kept);
    dropped
}

/// Drop faces with a repeated vertex or an exactly zero area. Returns how many were dropped.
fn drop_degenerate_faces(
    vertices: &[Vec3],
    faces: &mut Vec<[u32; 3]>,
    face_origin: &mut Vec<u32>,
) -> usize {
    retain_faces(faces, face_origin, |_, face| !is_degenerate(vertices, face))
}

fn is_degenerate(vertices: &[Vec3], [a, b, c]: [u32; 3]) -> bool {
    if a == b || b == c || c == a {
        return true;
    }
    let origin = vertices[a as usize];
    let normal = vec3::cross(
        vec3::sub(vertices[b as usize], origin),
        vec3::sub(vertices[c as usize], origin),
    );
    normal == [0.0; 3]
}

/// Drop faces whose vertex set equals that of an earlier face. Returns how many were dropped.
///
/// Only faces with the same smallest vertex can have the same set: the faces are bucketed by
/// it (a counting sort, positions ascending within a bucket) and compared within their
/// bucket, linear time where a sort of all the vertex sets took a sixth of the repair at 1M
/// triangles. `vertex_count`: more than any index in `faces`.
fn drop_duplicate_faces(
    faces: &mut Vec<[u32; 3]>,
    face_origin: &mut Vec<u32>,
    vertex_count: usize,
) -> usize {
    let (offsets, members) = faces_by_smallest_vertex(faces, vertex_count);
    let mut is_duplicate = vec![false; faces.len()];
    for bucket in offsets.windows(2) {
        let bucket = &members[bucket[0] as usize..bucket[1] as usize];
        mark_repeated_sets(faces, bucket, &mut is_duplicate);
    }
    retain_faces(faces, face_origin, |position, _| !is_duplicate[position])
}

/// The faces' positions grouped by their smallest vertex, as CSR `(offsets, members)`; each
/// group in ascending position.
fn faces_by_smallest_vertex(faces: &[[u32; 3]], vertex_count: usize) -> (Vec<u32>, Vec<u32>) {
    let smallest = |face: &[u32; 3]| face[0].min(face[1]).min(face[2]) as usize;
    let mut offsets = vec![0u32; vertex_count + 1];
    for face in faces {
        offsets[smallest(face) + 1] += 1;
    }
    for v in 0..vertex_count {
        offsets[v + 1] += offsets[v];
    }
    let mut next = offsets.clone();
    let mut members = vec![0u32; faces.len()];
    for (position, face) in faces.iter().enumerate() {
        let slot = &mut next[smallest(face)];
        members[*slot as usize] = position as u32;
        *slot += 1;
    }
    (offsets, members)
}

/// Buckets larger than this are sorted rather than compared pair by pair (a fan's centre
/// can be the smallest vertex of thousands of faces).
const PAIRWISE_BUCKET: usize = 32;

/// Mark every face of `bucket` (positions, ascending) whose vertex set an earlier one has.
fn mark_repeated_sets(faces: &[[u32; 3]], bucket: &[u32], is_duplicate: &mut [bool]) {
    let set = |position: u32| {
        let mut set = faces[position as usize];
        set.sort_unstable();
        set
    };
    if bucket.len() <= PAIRWISE_BUCKET {
        for (j, &later) in bucket.iter().enumerate().skip(1) {
            let later_set = set(later);
            if bucket[..j].iter().any(|&earlier| set(earlier) == later_set) {
                is_duplicate[later as usize] = true;
            }
        }
        return;
    }
    // Sorting by (vertex set, position) puts the first face of each set at the head of its run.
    let mut keyed: Vec<([u32; 3], u32)> = bucket.iter().map(|&p| (set(p), p)).collect();
    keyed.sort_unstable();
    for pair in keyed.windows(2) {
        if pair[0].0 == pair[1].0 {
            is_duplicate[pair[1].1 as usize] = true;
        }
    }
}

/// Drop the vertices no face refers to, keeping the order of the others, and renumber the
/// faces. Returns, for each old vertex, its new index or [`NONE`].
fn drop_unreferenced_vertices(vertices: &mut Vec<Vec3>, faces: &mut [[u32; 3]]) -> Vec<u32> {
    let mut new_index = vec![NONE; vertices.len()];
    for &v in faces.iter().flatten() {
        new_index[v as usize] = 0;
    }
    let mut kept = 0;
    for old in 0..vertices.len() {
        if new_index[old] != NONE {
            new_index[old] = kept as u32;
            vertices[kept] = vertices[old];
            kept += 1;
        }
    }
    vertices.truncate(kept);
    for v in faces.iter_mut().flatten() {
        *v = new_index[*v as usize];
    }
    new_index
}

// ---------------------------------------------------------------------------------------------
// Orientation
// ---------------------------------------------------------------------------------------------

/// The face across one edge of a face, when the edge is manifold.
#[derive(Debug, Clone, Copy)]
struct Neighbour {
    face: u32,
    /// Both faces traverse the shared edge in the same direction: their orientations disagree.
    same_direction: bool,
}

/// Edge adjacency of the faces, as far as orientation needs it.
struct FaceAdjacency {
    /// Across side `i` of face `f` (from corner `i` to corner `i + 1`), if manifold; `None`
    /// on a boundary or non-manifold edge.
    neighbours: Vec<[Option<Neighbour>; 3]>,
    /// Pairs of faces sharing a non-manifold edge: connected, but orientation does not pass.
    bridges: Vec<(u32, u32)>,
}

impl FaceAdjacency {
    /// The face lies on a boundary or a non-manifold edge.
    fn touches_open_edge(&self, face: usize) -> bool {
        self.neighbours[face].iter().any(Option::is_none)
    }
}

/// Side `side` of `face` as (from, to) vertex indices.
#[inline]
fn side_vertices(face: [u32; 3], side: usize) -> (u32, u32) {
    (face[side], face[(side + 1) % 3])
}

/// Whether `face` has the side `from` -> `to` (rather than `to` -> `from`).
#[inline]
fn traverses(face: [u32; 3], from: u32, to: u32) -> bool {
    (0..3).any(|side| side_vertices(face, side) == (from, to))
}

/// The side of `face` that `other` shares (both ends among its corners). After the clean-up
/// two faces share at most one side: sharing two would make them duplicates.
#[inline]
fn shared_side(face: [u32; 3], other: [u32; 3]) -> Option<usize> {
    (0..3).find(|&side| {
        let (from, to) = side_vertices(face, side);
        other.contains(&from) && other.contains(&to)
    })
}

/// The manifold neighbours of every face and the non-manifold bridges, from the topology's
/// face adjacency: a side shared with exactly one other face is manifold. One face per task
/// (each non-manifold edge's bridges recorded by its lowest face), so the result is the same
/// whatever the thread count.
fn face_adjacency(faces: &[[u32; 3]], topology: &Topology) -> Result<FaceAdjacency> {
    let per_face = |f: usize| {
        let (face, across) = (faces[f], topology.face_neighbors.row(f));
        let mut counts = [0usize; 3];
        let mut lowest = [0u32; 3]; // rows are sorted: the first face met on a side
        for &other in across {
            if let Some(side) = shared_side(face, faces[other as usize]) {
                lowest[side] = if counts[side] == 0 { other } else { lowest[side] };
                counts[side] += 1;
            }
        }
        let mut neighbours = [None; 3];
        let mut bridges = Vec::new();
        for side in 0..3 {
            let (from, to) = side_vertices(face, side);
            if counts[side] == 1 {
                let same_direction = traverses(faces[lowest[side] as usize], from, to);
                neighbours[side] = Some(Neighbour { face: lowest[side], same_direction });
            } else if counts[side] > 1 && (f as u32) < lowest[side] {
                // the edge's faces in order: this one, then the others on the side
                let mut previous = f as u32;
                for &other in across {
                    if shared_side(face, faces[other as usize]) == Some(side) {
                        bridges.push((previous, other));
                        previous = other;
                    }
                }
            }
        }
        (neighbours, bridges)
    };
    let (neighbours, bridges): (Vec<_>, Vec<_>) = (0..faces.len())
        .into_par_iter()
        .with_min_len(cancel::CHECK_INTERVAL)
        .map(|f| if cancel::is_requested() { ([None; 3], Vec::new()) } else { per_face(f) })
        .unzip();
    cancel::check()?;
    Ok(FaceAdjacency { neighbours, bridges: bridges.into_iter().flatten().collect() })
}

/// Faces reached from one start face through manifold edges, with a consistent orientation
/// where one exists. A closed component is a single patch; an open one may hold several,
/// separated by non-manifold edges.
struct Patches {
    patch_of: Vec<u32>,
    /// Face must be flipped to agree with the start face of its patch.
    flip: Vec<bool>,
    /// Per patch: some edge still joins two faces of disagreeing orientation.
    conflicted: Vec<bool>,
}

impl Patches {
    fn count(&self) -> usize {
        self.conflicted.len()
    }
}

/// Breadth-first propagation of orientation, each patch started from its lowest face.
fn propagate_orientation(adjacency: &FaceAdjacency) -> Result<Patches> {
    let face_count = adjacency.neighbours.len();
    let mut patches = Patches {
        patch_of: vec![NONE; face_count],
        flip: vec![false; face_count],
        conflicted: vec![],
    };
    let mut queue: Vec<u32> = Vec::new();
    for start in 0..face_count {
        if patches.patch_of[start] != NONE {
            continue;
        }
        let patch = patches.count() as u32;
        let mut conflicted = false;
        patches.patch_of[start] = patch;
        queue.clear();
        queue.push(start as u32);
        let mut head = 0;
        while let Some(&face) = queue.get(head) {
            cancel::check_every(head)?;
            head += 1;
            let face_flip = patches.flip[face as usize];
            for neighbour in adjacency.neighbours[face as usize].iter().flatten() {
                let wanted_flip = face_flip ^ neighbour.same_direction;
                let other = neighbour.face as usize;
                if patches.patch_of[other] == NONE {
                    patches.patch_of[other] = patch;
                    patches.flip[other] = wanted_flip;
                    queue.push(neighbour.face);
                } else if patches.flip[other] != wanted_flip {
                    conflicted = true;
                }
            }
        }
        patches.conflicted.push(conflicted);
    }
    Ok(patches)
}

/// Union-find over patches joined by non-manifold edges: the component root of each patch
/// (the lowest patch of its component, whatever the order of the bridges).
fn component_roots(patches: &Patches, bridges: &[(u32, u32)]) -> Vec<u32> {
    let mut sets = UnionFind::new(patches.count());
    for &(a, b) in bridges {
        sets.union(patches.patch_of[a as usize] as usize, patches.patch_of[b as usize] as usize);
    }
    sets.roots().into_iter().map(|root| root as u32).collect()
}

/// Per patch: the signed volume enclosed by its faces, with the propagated flips applied,
/// about the patch's centroid (so that a part far from the origin loses no precision).
fn signed_volumes(vertices: &[Vec3], faces: &[[u32; 3]], patches: &Patches) -> Vec<f64> {
    let corners = |face: [u32; 3]| face.map(|v| vertices[v as usize]);
    let mut centroid_sums = vec![[0.0; 3]; patches.count()];
    let mut corner_counts = vec![0usize; patches.count()];
    for (face, &patch) in faces.iter().zip(&patches.patch_of) {
        for corner in corners(*face) {
            let sum = &mut centroid_sums[patch as usize];
            *sum = vec3::add(*sum, corner);
        }
        corner_counts[patch as usize] += 3;
    }
    let centroids: Vec<Vec3> = centroid_sums
        .iter()
        .zip(&corner_counts)
        .map(|(&sum, &count)| vec3::scale(sum, 1.0 / count as f64))
        .collect();

    let mut volumes = vec![0.0; patches.count()];
    for (f, face) in faces.iter().enumerate() {
        let patch = patches.patch_of[f] as usize;
        let [a, b, c] = corners(*face).map(|p| vec3::sub(p, centroids[patch]));
        let determinant = vec3::dot(a, vec3::cross(b, c));
        let sign = if patches.flip[f] { -1.0 } else { 1.0 };
        volumes[patch] += sign * determinant / 6.0;
    }
    volumes
}

/// Make orientation consistent and closed components outward; fill the topology counts.
/// Returns the mesh's topology (flips change none of it).
fn orient(mesh: &mut Mesh, report: &mut RepairReport) -> Result<Topology> {
    let topology = Topology::try_build(mesh)?;
    let adjacency = face_adjacency(mesh.faces(), &topology)?;
    let patches = propagate_orientation(&adjacency)?;
    let closed = closed_patches(&patches, &adjacency);
    let invert = patch_inversions(mesh.vertices(), mesh.faces(), &patches, &closed);
    let mut flipped_faces = 0;
    for (f, face) in mesh.faces_mut().iter_mut().enumerate() {
        if patches.flip[f] != invert[patches.patch_of[f] as usize] {
            face.swap(1, 2);
            flipped_faces += 1;
        }
    }
    report.flipped_faces = flipped_faces;
    count_topology(&patches, &closed, &adjacency, report);
    report.boundary_edges = topology.boundary_edge_count;
    report.non_manifold_edges = topology.non_manifold_edge_count;
    Ok(topology)
}

/// Per patch: none of its faces lies on a boundary or non-manifold edge. Such a patch is a
/// whole closed component, since only non-manifold edges join patches.
fn closed_patches(patches: &Patches, adjacency: &FaceAdjacency) -> Vec<bool> {
    let mut closed = vec![true; patches.count()];
    for (face, &patch) in patches.patch_of.iter().enumerate() {
        closed[patch as usize] &= !adjacency.touches_open_edge(face);
    }
    closed
}

/// Per patch: whether to invert the propagated orientation. A closed orientable patch is
/// inverted when it encloses a negative volume; any other when that restores the input
/// orientation of more than half of its faces.
fn patch_inversions(
    vertices: &[Vec3],
    faces: &[[u32; 3]],
    patches: &Patches,
    closed: &[bool],
) -> Vec<bool> {
    let mut flipped_counts = vec![0usize; patches.count()];
    let mut sizes = vec![0usize; patches.count()];
    for (&patch, &flip) in patches.patch_of.iter().zip(&patches.flip) {
        flipped_counts[patch as usize] += flip as usize;
        sizes[patch as usize] += 1;
    }
    let volumes = signed_volumes(vertices, faces, patches);
    (0..patches.count())
        .map(|patch| {
            if closed[patch] && !patches.conflicted[patch] {
                volumes[patch] < 0.0
            } else {
                2 * flipped_counts[patch] > sizes[patch]
            }
        })
        .collect()
}

/// Fill the component counts of the report.
fn count_topology(
    patches: &Patches,
    closed: &[bool],
    adjacency: &FaceAdjacency,
    report: &mut RepairReport,
) {
    let roots = component_roots(patches, &adjacency.bridges);
    let mut component_conflicted = vec![false; patches.count()];
    for (patch, &root) in roots.iter().enumerate() {
        component_conflicted[root as usize] |= patches.conflicted[patch];
    }
    let is_root = |patch: &usize| roots[*patch] as usize == *patch;
    report.components = (0..patches.count()).filter(is_root).count();
    report.closed_components = closed.iter().filter(|&&c| c).count();
    report.non_orientable_components =
        (0..patches.count()).filter(|p| is_root(p) && component_conflicted[*p]).count();
}
