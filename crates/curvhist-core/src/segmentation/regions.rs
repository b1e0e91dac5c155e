//! Region growing (Section 4.1.2): connected faces of one class, across shared edges, form a
//! candidate region (breadth-first over the face adjacency CSR, linear time, seeds in face
//! order so the result is deterministic). A candidate is real when at least
//! `min_region_faces` of its faces lie more than `erosion` face steps inside it (default 2),
//! and when at most 2% of its inner edges are sharp (a band of intermediate curvature along a
//! crease holds the crease): thin strips of intermediate curvature along edges are not
//! regions. [`flood_fill`] is the one breadth-first fill of the whole segmentation.

use super::recursion::{State, EDGE, NO_COMPONENT};
use crate::topology::Csr;

/// Face steps of the interior test by default. Measured on the synthetic set (mean over the
/// parts, F1 at noise 0 / 0.05 / 0.15): 1 step 0.915 / 0.844 / 0.558, 2 steps 0.937 / 0.871 /
/// 0.739, 3 steps 0.885 / 0.869 / 0.696, the ring count 0.915 / 0.867 / 0.696.
pub const DEFAULT_EROSION: usize = 2;

/// Largest share of a real region's inner edges that may be sharp (normal angle above the
/// smooth angle): far above the noise's share (under 0.1% at 0.15 mean edge on the synthetic
/// set) and far below a crease band's (one sharp edge per band width, 10-30%).
pub(super) const MAX_SHARP_EDGE_SHARE: f64 = 0.02;

/// Breadth-first flood over the face adjacency from the faces already in `members` (marked by
/// the caller): a neighbour `g` of a member `f` joins when `claim(f, g)` says so, and `claim`
/// marks it so that it is not claimed twice. `members` ends holding the set in visit order.
pub(super) fn flood_fill(
    adjacency: &Csr,
    members: &mut Vec<u32>,
    mut claim: impl FnMut(usize, usize) -> bool,
) {
    let mut head = 0;
    while head < members.len() {
        let f = members[head] as usize;
        head += 1;
        for &g in adjacency.row(f) {
            if claim(f, g as usize) {
                members.push(g);
            }
        }
    }
}

impl State<'_> {
    /// Connected faces of one non-edge class within the node (breadth-first, seeds in the
    /// node's face order, so the result is deterministic).
    pub(super) fn components(&mut self, faces: &[u32], stamp: u32) -> Vec<Vec<u32>> {
        let adjacency = &self.surface.topology.face_neighbors;
        let mut components = Vec::new();
        for &seed in faces {
            let s = seed as usize;
            if self.face_class[s] == EDGE || self.face_component[s] != NO_COMPONENT {
                continue;
            }
            let id = components.len() as u32;
            let class = self.face_class[s];
            let mut members = vec![seed];
            self.face_component[s] = id;
            flood_fill(adjacency, &mut members, |_, g| {
                let joins = self.face_node[g] == stamp
                    && self.face_class[g] == class
                    && self.face_component[g] == NO_COMPONENT;
                if joins {
                    self.face_component[g] = id;
                }
                joins
            });
            components.push(members);
        }
        components
    }

    /// At least `min_region_faces` faces more than `erosion` steps from the component border,
    /// and no crease inside ([`MAX_SHARP_EDGE_SHARE`]). A face is on the border when a
    /// neighbour is outside the component (mesh boundary edges do not count).
    pub(super) fn is_real(&mut self, component: &[u32], stamp: u32) -> bool {
        let needed = self.options.min_region_faces;
        if component.len() < needed {
            return false;
        }
        let id = self.face_component[component[0] as usize];
        let inside = |g: usize, s: &Self| s.face_node[g] == stamp && s.face_component[g] == id;
        // A band along a crease is no region: its inside holds the crease's sharp edges.
        if self.holds_crease(component, |g| inside(g, self), self.surface.smooth_cos) {
            return false;
        }
        component.len() - self.shallow_faces(component, stamp, id) >= needed
    }

    /// Faces of the component within `erosion` steps of its border: multi-source breadth-first
    /// distance from the border faces, stopped at the erosion depth.
    fn shallow_faces(&mut self, component: &[u32], stamp: u32, id: u32) -> usize {
        let adjacency = &self.surface.topology.face_neighbors;
        let inside = |g: usize, s: &Self| s.face_node[g] == stamp && s.face_component[g] == id;
        let mut frontier: Vec<u32> = Vec::new();
        for &f in component {
            let border = adjacency.row(f as usize).iter().any(|&g| !inside(g as usize, self));
            self.face_depth[f as usize] = if border { 1 } else { 0 };
            if border {
                frontier.push(f);
            }
        }
        let mut shallow = frontier.len();
        let mut depth = 1u16;
        while (depth as usize) < self.erosion && !frontier.is_empty() {
            depth += 1;
            let mut next = Vec::new();
            for &f in &frontier {
                for &g in adjacency.row(f as usize) {
                    let g_ = g as usize;
                    if inside(g_, self) && self.face_depth[g_] == 0 {
                        self.face_depth[g_] = depth;
                        next.push(g);
                    }
                }
            }
            shallow += next.len();
            frontier = next;
        }
        shallow
    }

    /// More than [`MAX_SHARP_EDGE_SHARE`] of the inner edges of `faces` (both faces `inside`)
    /// join normals whose cosine is below `sharp_below`.
    pub(super) fn holds_crease(
        &self,
        faces: &[u32],
        inside: impl Fn(usize) -> bool,
        sharp_below: f64,
    ) -> bool {
        let adjacency = &self.surface.topology.face_neighbors;
        let (mut inner, mut sharp) = (0usize, 0usize);
        for &f in faces {
            for &g in adjacency.row(f as usize) {
                if g > f && inside(g as usize) {
                    inner += 1;
                    let c = self.surface.normal_cosine(f as usize, g as usize);
                    sharp += (c < sharp_below) as usize;
                }
            }
        }
        (sharp as f64) > MAX_SHARP_EDGE_SHARE * inner as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flood_fill_visits_what_it_claims_in_breadth_first_order() {
        // A path 0 - 1 - 2 - 3 - 4 with 2 refused: only 0 and 1 are reached from 0.
        let adjacency =
            Csr { offsets: vec![0, 1, 3, 5, 7, 8], indices: vec![1, 0, 2, 1, 3, 2, 4, 3] };
        let mut seen = [true, false, false, false, false];
        let mut members = vec![0];
        flood_fill(&adjacency, &mut members, |_, g| {
            let joins = !seen[g] && g != 2;
            seen[g] |= joins;
            joins
        });
        assert_eq!(members, vec![0, 1]);
        let mut members = vec![4, 0];
        let mut seen = [true, false, false, false, true];
        flood_fill(&adjacency, &mut members, |_, g| {
            let joins = !seen[g];
            seen[g] |= joins;
            joins
        });
        assert_eq!(members, vec![4, 0, 3, 1, 2]);
    }
}
