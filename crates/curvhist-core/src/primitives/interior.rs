//! Step 1 of the primitive detection (paper Section 4.2): the regions' faces and the interior
//! vertices whose curvature the histograms may use.
//!
//! Curvature near a region's border mixes both sides (the estimator reaches `rings` rings), so
//! a vertex counts as interior at graph distance at least `rings + 1` from any vertex touching
//! another region or the mesh boundary; the erosion is reduced ring by ring when too few remain.

use rayon::prelude::*;

use super::region::Context;
use crate::mesh::Mesh;
use crate::topology::Topology;

/// Fewest interior vertices the histograms want before the erosion is reduced.
pub const MIN_INTERIOR: usize = 12;

/// The distinct labels (ascending, negative ones left out) and each face's index among them
/// (`usize::MAX` for a negative label). Labels are dense in every caller (`0..R`), so a table
/// as long as the largest label finds them without sorting; sparse labels are sorted.
fn dense_index(labels: &[i64]) -> (Vec<i64>, Vec<usize>) {
    let largest = labels.par_iter().copied().max().unwrap_or(-1);
    if largest < 0 || largest as usize > 2 * labels.len() + 1024 {
        return sorted_index(labels);
    }
    let mut slot = vec![usize::MAX; largest as usize + 1];
    labels.iter().filter(|&&l| l >= 0).for_each(|&l| slot[l as usize] = 0);
    let mut unique = Vec::new();
    for (label, s) in slot.iter_mut().enumerate().filter(|(_, s)| **s == 0) {
        *s = unique.len();
        unique.push(label as i64);
    }
    let index = labels.par_iter().map(|&l| if l >= 0 { slot[l as usize] } else { usize::MAX });
    (unique, index.collect())
}

/// [`dense_index`] by sorting the labels.
fn sorted_index(labels: &[i64]) -> (Vec<i64>, Vec<usize>) {
    let mut unique: Vec<i64> = labels.iter().copied().filter(|&l| l >= 0).collect();
    unique.par_sort_unstable();
    unique.dedup();
    let index = labels.par_iter().map(|l| {
        if *l >= 0 {
            unique.binary_search(l).unwrap_or(usize::MAX)
        } else {
            usize::MAX
        }
    });
    let index = index.collect();
    (unique, index)
}

/// Faces grouped by label (counting sort over the dense label index).
pub(super) struct Regions {
    pub(super) labels: Vec<i64>,
    offsets: Vec<usize>,
    faces: Vec<u32>,
}

impl Regions {
    pub(super) fn build(labels: &[i64]) -> Regions {
        let (unique, index) = dense_index(labels);
        let mut offsets = vec![0usize; unique.len() + 1];
        for &i in index.iter().filter(|&&i| i != usize::MAX) {
            offsets[i + 1] += 1;
        }
        for i in 0..unique.len() {
            offsets[i + 1] += offsets[i];
        }
        let mut cursor = offsets.clone();
        let mut faces = vec![0u32; offsets[unique.len()]];
        for (f, &i) in index.iter().enumerate() {
            if i != usize::MAX {
                faces[cursor[i]] = f as u32;
                cursor[i] += 1;
            }
        }
        Regions { labels: unique, offsets, faces }
    }

    pub(super) fn faces(&self, r: usize) -> &[u32] {
        &self.faces[self.offsets[r]..self.offsets[r + 1]]
    }
}

/// Label of each vertex when all its faces share it and it is not on the mesh boundary;
/// `BORDER` when it touches two labels or the boundary, `NONE` without labelled faces.
const BORDER: i64 = i64::MIN;
const NONE: i64 = i64::MIN + 1;

pub(super) fn vertex_regions(mesh: &Mesh, topology: &Topology, labels: &[i64]) -> Vec<i64> {
    (0..mesh.vertex_count())
        .into_par_iter()
        .map(|v| {
            let faces = topology.vertex_faces.row(v);
            let Some(&first) = faces.first() else {
                return NONE;
            };
            let label = labels[first as usize];
            if topology.boundary_vertex[v]
                || faces.iter().any(|&f| labels[f as usize] != label)
                || label < 0
            {
                return if label < 0 && faces.iter().all(|&f| labels[f as usize] < 0) {
                    NONE
                } else {
                    BORDER
                };
            }
            label
        })
        .collect()
}

/// Graph distance of each vertex to the nearest `BORDER` vertex, capped at `cap`.
pub(super) fn border_depth(topology: &Topology, vertex_region: &[i64], cap: usize) -> Vec<u8> {
    let cap = cap.min(250) as u8;
    let mut depth = vec![cap; vertex_region.len()];
    let mut frontier: Vec<u32> = Vec::new();
    for (v, &r) in vertex_region.iter().enumerate() {
        if r == BORDER {
            depth[v] = 0;
            frontier.push(v as u32);
        }
    }
    let mut level = 0u8;
    while !frontier.is_empty() && level + 1 < cap {
        level += 1;
        let mut next = Vec::new();
        for &v in &frontier {
            for &w in topology.vertex_neighbors.row(v as usize) {
                if depth[w as usize] > level {
                    depth[w as usize] = level;
                    next.push(w);
                }
            }
        }
        frontier = next;
    }
    depth
}

impl Context<'_> {
    /// Region vertices far enough from the border, reducing the erosion when too few remain.
    pub(super) fn interior(&self, label: i64, vertices: &[u32]) -> (Vec<u32>, usize) {
        let usable = |v: u32| {
            let v = v as usize;
            self.curvature.kmin[v].is_finite() && self.curvature.kmax[v].is_finite()
        };
        let wanted = MIN_INTERIOR.max(vertices.len() * 15 / 100);
        for erosion in (1..=self.curvature.rings + 1).rev() {
            let chosen: Vec<u32> = vertices
                .iter()
                .copied()
                .filter(|&v| {
                    self.vertex_region[v as usize] == label
                        && self.depth[v as usize] as usize >= erosion
                        && usable(v)
                })
                .collect();
            if chosen.len() >= wanted || (erosion == 1 && chosen.len() >= 3) {
                return (chosen, erosion);
            }
        }
        (vertices.iter().copied().filter(|&v| usable(v)).collect(), 0)
    }

    /// Whether vertex `v` is one of region `label`'s own (touches no other region nor the
    /// mesh boundary).
    pub(super) fn owns(&self, label: i64, v: u32) -> bool {
        self.vertex_region[v as usize] == label
    }
}
