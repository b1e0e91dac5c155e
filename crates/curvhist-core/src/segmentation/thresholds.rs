//! Edge extraction with multiple thresholds (Section 4.1.1, Fig. 12-13), at every recursion
//! node: the KDE histogram of the node's vertex values, its robust peaks and valleys, the
//! valleys at most `valley_fraction` of the dominant peak (one per gap between peaks,
//! [`crate::analysis::significant_valleys`]). Each interval between consecutive thresholds that
//! holds a histogram peak is homogeneous ("uniform"); intervals without a peak are tails and
//! transitions ("edge"). With `multiple_thresholds = false` only the extreme pair of thresholds
//! is used: the paper's literal two-threshold edge extraction. A face takes the class its
//! majority of vertices holds (two of three; otherwise edge), the start of the region growing
//! of Section 4.1.2 ([`super::regions`]).

use super::options::SegmentationOptions;
use super::recursion::{Child, State, EDGE, NO_COMPONENT};
use super::result::{NodeOutcome, TreeNode};
use crate::analysis::{peaks_and_valleys, significant_valleys};
use crate::histogram::kde;

/// The thresholds of one node and the intervals they bound.
struct Thresholds {
    /// Ascending thresholds.
    values: Vec<f64>,
    /// `-inf, thresholds..., +inf`: interval i is `(bounds[i], bounds[i + 1]]`.
    bounds: Vec<f64>,
    /// Interval i is uniform: it holds a histogram peak.
    uniform: Vec<bool>,
}

impl Thresholds {
    /// Vertex class: the index of its uniform interval, or [`EDGE`].
    fn class(&self, value: f64) -> u16 {
        if !value.is_finite() {
            return EDGE;
        }
        let interval = self.values.partition_point(|&t| t < value);
        if self.uniform[interval] {
            interval as u16
        } else {
            EDGE
        }
    }
}

/// The histogram of the node's `values`, summarized into `node`, and its thresholds; `None`
/// (with the node's outcome) when the histogram cannot be built, the depth limit is reached or
/// there is no significant valley.
fn node_thresholds(
    values: &[f64],
    options: &SegmentationOptions,
    node: &mut TreeNode,
) -> Option<Thresholds> {
    let Ok(histogram) = kde(values, &options.histogram) else {
        node.outcome = NodeOutcome::NoThreshold;
        return None;
    };
    let moments = crate::analysis::moments(&histogram);
    node.mean = moments.mean;
    node.std = moments.std;
    let extrema = peaks_and_valleys(&histogram.density, options.window);
    let centers = &histogram.centers;
    node.peaks = extrema.peaks.iter().map(|&i| centers[i]).collect();
    node.valleys = extrema.valleys.iter().map(|&i| centers[i]).collect();
    if node.depth >= options.max_depth {
        node.outcome = NodeOutcome::DepthLimit;
        return None;
    }
    let significant = significant_valleys(&histogram.density, &extrema, options.valley_fraction)
        .unwrap_or_default();
    let mut thresholds: Vec<f64> = significant.iter().map(|&i| centers[i]).collect();
    if !options.multiple_thresholds && thresholds.len() > 2 {
        thresholds = vec![thresholds[0], thresholds[thresholds.len() - 1]];
    }
    node.thresholds = thresholds.clone();
    if thresholds.is_empty() {
        node.outcome = NodeOutcome::NoThreshold;
        return None;
    }
    let mut bounds = Vec::with_capacity(thresholds.len() + 2);
    bounds.push(f64::NEG_INFINITY);
    bounds.extend_from_slice(&thresholds);
    bounds.push(f64::INFINITY);
    let uniform: Vec<bool> =
        bounds.windows(2).map(|w| node.peaks.iter().any(|&p| p > w[0] && p < w[1])).collect();
    node.uniform_intervals =
        bounds.windows(2).zip(&uniform).filter(|(_, &u)| u).map(|(w, _)| (w[0], w[1])).collect();
    Some(Thresholds { values: thresholds, bounds, uniform })
}

/// Face class by majority of its vertices' classes (two of three), else [`EDGE`].
fn majority([a, b, c]: [u16; 3]) -> u16 {
    if a == b || a == c {
        a
    } else if b == c {
        b
    } else {
        EDGE
    }
}

impl State<'_> {
    /// Thresholds from the histogram of `values` over the node's vertices, classes, candidate
    /// regions; `Some(children)` when at least two are real. Fills the node's summary.
    pub(super) fn histogram_split(
        &mut self,
        values: &[f64],
        node_vertices: &[u32],
        faces: &[u32],
        stamp: u32,
        node: &mut TreeNode,
    ) -> Option<Vec<Child>> {
        let node_values: Vec<f64> = node_vertices.iter().map(|&v| values[v as usize]).collect();
        let thresholds = node_thresholds(&node_values, self.options, node)?;
        self.classify(values, node_vertices, faces, &thresholds);
        let components = self.components(faces, stamp);
        node.candidates = components.len();
        let real: Vec<bool> = components.iter().map(|c| self.is_real(c, stamp)).collect();
        node.real_regions = real.iter().filter(|&&r| r).count();
        if node.real_regions < 2 {
            node.outcome = NodeOutcome::SingleRegion;
            return None;
        }
        node.outcome = NodeOutcome::Split;
        let children: Vec<Child> = components
            .into_iter()
            .zip(real)
            .filter(|(_, r)| *r)
            .map(|(mut c, _)| {
                let class = self.face_class[c[0] as usize] as usize;
                // Ascending face order: the child's passes then walk the arrays in order.
                c.sort_unstable();
                (c, (thresholds.bounds[class], thresholds.bounds[class + 1]))
            })
            .collect();
        node.edge_faces = faces.len() - children.iter().map(|(c, _)| c.len()).sum::<usize>();
        Some(children)
    }

    /// Class of the node's vertices and faces; the faces' components reset.
    fn classify(
        &mut self,
        values: &[f64],
        node_vertices: &[u32],
        faces: &[u32],
        thresholds: &Thresholds,
    ) {
        for &v in node_vertices {
            self.vertex_class[v as usize] = thresholds.class(values[v as usize]);
        }
        let mesh_faces = self.surface.mesh.faces();
        for &f in faces {
            let classes = mesh_faces[f as usize].map(|v| self.vertex_class[v as usize]);
            self.face_class[f as usize] = majority(classes);
            self.face_component[f as usize] = NO_COMPONENT;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_face_takes_the_class_of_two_of_its_vertices() {
        assert_eq!(majority([1, 1, 2]), 1);
        assert_eq!(majority([1, 2, 1]), 1);
        assert_eq!(majority([2, 1, 1]), 1);
        assert_eq!(majority([0, 1, 2]), EDGE);
        assert_eq!(majority([EDGE, EDGE, 0]), EDGE);
    }

    #[test]
    fn vertices_in_a_peakless_interval_or_nan_are_edge() {
        // Thresholds -0.1 and 0.1; peaks only in the outer intervals.
        let thresholds = Thresholds {
            values: vec![-0.1, 0.1],
            bounds: vec![f64::NEG_INFINITY, -0.1, 0.1, f64::INFINITY],
            uniform: vec![true, false, true],
        };
        assert_eq!(thresholds.class(-0.5), 0);
        assert_eq!(thresholds.class(-0.1), 0, "intervals are closed above");
        assert_eq!(thresholds.class(0.0), EDGE);
        assert_eq!(thresholds.class(0.2), 2);
        assert_eq!(thresholds.class(f64::NAN), EDGE);
    }

    #[test]
    fn two_separated_modes_give_a_threshold_between_them_and_one_in_each_tail() {
        let values: Vec<f64> = (0..2000)
            .map(|i| if i % 2 == 0 { -0.3 } else { 0.3 } + (i % 7) as f64 * 1e-3)
            .collect();
        let options = SegmentationOptions::default();
        let mut node = TreeNode::new(0, None, 0, 0, values.len());
        let thresholds = node_thresholds(&values, &options, &mut node).expect("a threshold");
        // One threshold in each tail, one between the modes; the tails are edge intervals.
        let t = &thresholds.values;
        assert_eq!(t.len(), 3, "thresholds {t:?}");
        assert!(t[0] < -0.3 && t[1] > -0.29 && t[1] < 0.29 && t[2] > 0.3, "thresholds {t:?}");
        assert_eq!(thresholds.uniform, vec![false, true, true, false]);
        assert_eq!(node.peaks.len(), 2);
    }

    #[test]
    fn the_depth_limit_stops_after_the_summary() {
        let values = vec![0.0; 100];
        let options = SegmentationOptions { max_depth: 0, ..Default::default() };
        let mut node = TreeNode::new(0, None, 0, 0, values.len());
        assert!(node_thresholds(&values, &options, &mut node).is_none());
        assert_eq!(node.outcome, NodeOutcome::DepthLimit);
        assert_eq!(node.peaks.len(), 1);
    }
}
