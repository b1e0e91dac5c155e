//! The region as a small graph: local face indices, geometry per face, the face adjacency
//! restricted to the region, and a deterministic breadth-first fill.

use super::{SplitContext, MAX_FIT_POINTS};
use crate::vec3::{add, cross, norm, scale, sub};
use crate::Vec3;

/// The region's faces with local indices: geometry per face and the face adjacency restricted
/// to the region (compressed rows).
pub(super) struct Region {
    /// Global face indices, ascending; local face `i` is `faces[i]`.
    pub(super) faces: Vec<u32>,
    /// Local vertex indices of each face's corners.
    pub(super) corners: Vec<[u32; 3]>,
    pub(super) points: Vec<Vec3>,
    pub(super) centroid: Vec<Vec3>,
    /// Unit face normal, or `None` for a degenerate face.
    pub(super) normal: Vec<Option<Vec3>>,
    pub(super) area: Vec<f64>,
    pub(super) offsets: Vec<usize>,
    pub(super) neighbors: Vec<u32>,
}

impl Region {
    pub(super) fn build(ctx: &SplitContext<'_>, faces: &[u32]) -> Option<Region> {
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

    pub(super) fn face_geometry(&mut self, face_normals: &[Vec3]) {
        for (i, corners) in self.corners.iter().enumerate() {
            let [a, b, c] = corners.map(|v| self.points[v as usize]);
            self.centroid.push(scale(add(add(a, b), c), 1.0 / 3.0));
            self.area.push(0.5 * norm(cross(sub(b, a), sub(c, a))));
            let n = face_normals[self.faces[i] as usize];
            self.normal.push(n.iter().all(|x| x.is_finite()).then_some(n));
        }
    }

    pub(super) fn len(&self) -> usize {
        self.faces.len()
    }

    #[inline]
    pub(super) fn neighbors(&self, f: usize) -> &[u32] {
        &self.neighbors[self.offsets[f]..self.offsets[f + 1]]
    }

    /// Distinct vertices of `members`, strided to at most [`MAX_FIT_POINTS`].
    pub(super) fn sample_points(&self, members: &[u32]) -> Vec<Vec3> {
        let mut vertices: Vec<u32> =
            members.iter().flat_map(|&f| self.corners[f as usize]).collect();
        vertices.sort_unstable();
        vertices.dedup();
        let stride = vertices.len().div_ceil(MAX_FIT_POINTS).max(1);
        vertices.iter().step_by(stride).map(|&v| self.points[v as usize]).collect()
    }

    /// Centroids and normals of `members` with a defined normal, strided likewise.
    pub(super) fn sample_faces(&self, members: &[u32]) -> (Vec<Vec3>, Vec<Vec3>) {
        let usable: Vec<u32> =
            members.iter().copied().filter(|&f| self.normal[f as usize].is_some()).collect();
        let stride = usable.len().div_ceil(MAX_FIT_POINTS).max(1);
        usable
            .iter()
            .step_by(stride)
            .filter_map(|&f| Some((self.centroid[f as usize], self.normal[f as usize]?)))
            .unzip()
    }

    pub(super) fn total_area(&self, members: impl Iterator<Item = usize>) -> f64 {
        members.map(|f| self.area[f]).sum()
    }
}

/// Breadth-first fill from `seeds` over faces that are `free` and `accepted`, in index order
/// per level (deterministic). Returns the faces reached, ascending.
pub(super) fn flood(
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
