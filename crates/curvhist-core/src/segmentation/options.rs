//! Options of the segmentation (Section 4.1) and the curvature it thresholds: which normalized
//! curvature the histograms are built from, the histogram spec of Section 3.1, and the switches
//! of each stage. Lengths are in mesh graph steps (rings, face steps), curvatures normalized by
//! the mean edge length: nothing depends on the mesh's scale.

use crate::refine::{RefineMode, RefineOptions};
use rayon::prelude::*;

use crate::curvature::Curvature;
use crate::error::{Error, Result};
use crate::histogram::{kde, HistogramSpec};
use crate::normals::NormalWeighting;

/// Which normalized curvature the segmentation thresholds (its "curvature" option).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SegmentationCurvature {
    /// `max(|kmin|, |kmax|)`: one-sided, strongest on cylinders and fillets.
    AbsMax,
    /// The principal curvature of largest magnitude, with its sign (convex positive).
    SignedMax,
    /// Mean curvature `(kmin + kmax) / 2`, the paper's histogram.
    Mean,
}

impl SegmentationCurvature {
    /// The curvature tried where this one does not split a node (a sphere and a cylinder of
    /// one radius share their largest curvature, not the other): for
    /// [`SegmentationCurvature::SignedMax`] and [`SegmentationCurvature::AbsMax`] the other
    /// principal curvature (the smaller in magnitude; absolute for AbsMax), for
    /// [`SegmentationCurvature::Mean`] the signed largest one.
    pub fn secondary_values(self, curvature: &Curvature, mean_edge: f64) -> Option<Vec<f64>> {
        let pick = |a: f64, b: f64| -> f64 {
            let (smaller, larger) = if a.abs() > b.abs() { (b, a) } else { (a, b) };
            match self {
                SegmentationCurvature::AbsMax => smaller.abs(),
                SegmentationCurvature::SignedMax => smaller,
                SegmentationCurvature::Mean => larger,
            }
        };
        Some(
            curvature
                .kmin
                .par_iter()
                .zip(&curvature.kmax)
                .map(|(&a, &b)| pick(a, b) * mean_edge)
                .collect(),
        )
    }

    /// Per-vertex values of this curvature, multiplied by `mean_edge` (NaN where curvature is
    /// NaN).
    pub fn values(self, curvature: &Curvature, mean_edge: f64) -> Vec<f64> {
        curvature
            .kmin
            .par_iter()
            .zip(&curvature.kmax)
            .map(|(&a, &b)| {
                let v = match self {
                    SegmentationCurvature::AbsMax => a.abs().max(b.abs()),
                    SegmentationCurvature::SignedMax => {
                        if a.abs() > b.abs() {
                            a
                        } else {
                            b
                        }
                    }
                    SegmentationCurvature::Mean => 0.5 * (a + b),
                };
                v * mean_edge
            })
            .collect()
    }
}

/// Options of [`super::segment`] and [`super::segment_values`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentationOptions {
    /// Curvature the thresholds are applied to. Default [`SegmentationCurvature::Mean`], the
    /// paper's (measured best in F1 up to noise 0.15, see `docs/segmentation.md`).
    pub curvature: SegmentationCurvature,
    /// Histogram bins, range and kernel width (normalized units). Default the paper's
    /// 1001 bins over [-2, 2], h = 0.01.
    pub histogram: HistogramSpec,
    /// Half-width in bins of the robust extremum window (Sec. 3.2.1). Default 3.
    pub window: usize,
    /// Valleys deeper than this fraction of the dominant peak may be thresholds. Default 0.3.
    /// Raising it accepts shallower valleys (more splits, more noise splits).
    pub valley_fraction: f64,
    /// Every valley pair as thresholds (Fig. 13); `false`: only the extreme pair (Fig. 12).
    pub multiple_thresholds: bool,
    /// Curvature estimator rings; `None` = chosen from the histogram
    /// ([`super::choose_rings`]).
    pub rings: Option<usize>,
    /// Noise the scale choice aims at, in kernel widths h. Default 1.5 (the paper warns the
    /// analysis breaks down when the curvature noise nears h; measured on the synthetic set,
    /// 1.0 picks one ring more than needed at noise 0.05 and 0.15 and loses 0.03-0.04 F1, 1.5
    /// and 2.0 choose the same rings, 3.0 too few). Lowering it picks wider rings.
    pub noise_target: f64,
    /// Upper limit of the chosen ring count. Default 5.
    pub max_rings: usize,
    /// Vertex normal weighting of the curvature estimator. Default Max.
    pub normal_weighting: NormalWeighting,
    /// A candidate region is real when at least this many of its faces are more than
    /// `erosion` face steps from its border. Default 10; raising it drops small features.
    pub min_region_faces: usize,
    /// Face steps of the interior test; `None` = [`super::DEFAULT_EROSION`] (2).
    pub erosion: Option<usize>,
    /// Recursion depth limit (the root has depth 0). Default 12; a safeguard only.
    pub max_depth: usize,
    /// Leave edge faces unassigned (label -1) instead of handing them back to regions.
    pub keep_edges: bool,
    /// Hand edge faces back in two passes: first only faces whose value lies in the
    /// homogeneous interval a region was found in; connected leftovers of at least
    /// `min_region_faces` faces then become regions of their own (narrow fillets, chamfers and
    /// strips whose every vertex is near an edge), the rest join the most similar neighbour.
    pub bounded_growth: bool,
    /// Where the segmentation curvature does not split a node, try the other principal
    /// curvature ([`SegmentationCurvature::secondary_values`]). Default true.
    pub secondary_split: bool,
    /// Where the histogram does not split a node (or the node is too small for one) and more
    /// than 2% of its inner edges are creases (normal angle above `20 deg + 8 x` the lower
    /// quartile of the angles), split it into its crease-bounded patches, whatever their size;
    /// regions below such a split are cut along creases again after the hand-back. Default
    /// true; what makes sparse CAD tessellations (planes of a few long triangles, no vertex off
    /// a crease) segmentable. No effect on the synthetic set's dense meshes at noise 0-0.3 but
    /// for the striped variant.
    pub crease_split: bool,
    /// Verify and refine the regions by fitted primitives ([`crate::refine`]): merge, move
    /// boundaries, split, type free forms "other". Default [`RefineMode::Fit`]; `None` is the
    /// paper's histogram-only segmentation. Ignored with `keep_edges`.
    pub refine: RefineMode,
    /// Options of the refinement (merge, boundary step, split, smoothness weight).
    pub refine_options: RefineOptions,
}

impl Default for SegmentationOptions {
    fn default() -> Self {
        SegmentationOptions {
            curvature: SegmentationCurvature::Mean,
            histogram: HistogramSpec::default(),
            window: 3,
            valley_fraction: crate::analysis::DEFAULT_VALLEY_FRACTION,
            multiple_thresholds: true,
            rings: None,
            noise_target: 1.5,
            max_rings: 5,
            normal_weighting: NormalWeighting::Max,
            min_region_faces: 10,
            erosion: None,
            max_depth: 12,
            keep_edges: false,
            bounded_growth: true,
            secondary_split: true,
            crease_split: true,
            refine: RefineMode::Fit,
            refine_options: RefineOptions::default(),
        }
    }
}

impl SegmentationOptions {
    /// One clear [`Error::InvalidParameter`] for the first invalid option.
    pub(super) fn validate(&self) -> Result<()> {
        let invalid = |m: String| Err(Error::InvalidParameter(m));
        if !(self.valley_fraction > 0.0 && self.valley_fraction <= 1.0) {
            return invalid(format!(
                "valley_fraction must be in (0, 1], got {}",
                self.valley_fraction
            ));
        }
        if !(self.noise_target > 0.0 && self.noise_target.is_finite()) {
            return invalid(format!("noise_target must be positive, got {}", self.noise_target));
        }
        if self.rings == Some(0) {
            return invalid("rings must be at least 1".into());
        }
        if self.max_rings == 0 || self.max_rings > 16 {
            return invalid(format!("max_rings must be in [1, 16], got {}", self.max_rings));
        }
        if self.min_region_faces == 0 {
            return invalid("min_region_faces must be at least 1".into());
        }
        if self.histogram.bins > 100_000 {
            return invalid(format!(
                "histogram bins must be at most 100000, got {}",
                self.histogram.bins
            ));
        }
        let refine = &self.refine_options;
        if !(refine.test_level > 0.0 && refine.test_level < 0.5) {
            return invalid(format!("refine_level must be in (0, 0.5), got {}", refine.test_level));
        }
        if refine.fit_points < 10 {
            return invalid(format!(
                "refine_fit_points must be at least 10, got {}",
                refine.fit_points
            ));
        }
        if !(refine.smoothness >= 0.0 && refine.smoothness.is_finite()) {
            return invalid(format!(
                "refine_smoothness must be finite and >= 0, got {}",
                refine.smoothness
            ));
        }
        // The histogram checks its own spec; run them now for a clear early error.
        kde(&[], &self.histogram).map(|_| ())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curvature(kmin: Vec<f64>, kmax: Vec<f64>) -> Curvature {
        let n = kmin.len();
        Curvature {
            mean: kmin.iter().zip(&kmax).map(|(a, b)| 0.5 * (a + b)).collect(),
            gauss: kmin.iter().zip(&kmax).map(|(a, b)| a * b).collect(),
            kmin,
            kmax,
            dmin: vec![[0.0; 3]; n],
            dmax: vec![[0.0; 3]; n],
            normals: vec![[0.0, 0.0, 1.0]; n],
            undefined_count: 0,
        }
    }

    #[test]
    fn each_curvature_and_its_secondary_on_a_saddle_and_a_cylinder() {
        // Saddle (-3, 1) and cylinder (0, 2), mean edge 0.5.
        let k = curvature(vec![-3.0, 0.0], vec![1.0, 2.0]);
        let values = |c: SegmentationCurvature| c.values(&k, 0.5);
        let secondary = |c: SegmentationCurvature| c.secondary_values(&k, 0.5).unwrap();
        assert_eq!(values(SegmentationCurvature::Mean), vec![-0.5, 0.5]);
        assert_eq!(values(SegmentationCurvature::SignedMax), vec![-1.5, 1.0]);
        assert_eq!(values(SegmentationCurvature::AbsMax), vec![1.5, 1.0]);
        assert_eq!(secondary(SegmentationCurvature::Mean), vec![-1.5, 1.0]);
        assert_eq!(secondary(SegmentationCurvature::SignedMax), vec![0.5, 0.0]);
        assert_eq!(secondary(SegmentationCurvature::AbsMax), vec![0.5, 0.0]);
    }

    fn refined(refine_options: RefineOptions) -> SegmentationOptions {
        SegmentationOptions { refine_options, ..Default::default() }
    }

    #[test]
    fn invalid_options_name_the_option() {
        let bad = [
            SegmentationOptions { valley_fraction: 0.0, ..Default::default() },
            SegmentationOptions { noise_target: f64::NAN, ..Default::default() },
            SegmentationOptions { rings: Some(0), ..Default::default() },
            SegmentationOptions { max_rings: 17, ..Default::default() },
            SegmentationOptions { min_region_faces: 0, ..Default::default() },
            refined(RefineOptions { test_level: 0.5, ..Default::default() }),
            refined(RefineOptions { fit_points: 9, ..Default::default() }),
            refined(RefineOptions { smoothness: -1.0, ..Default::default() }),
        ];
        let names = [
            "valley_fraction",
            "noise_target",
            "rings",
            "max_rings",
            "min_region_faces",
            "refine_level",
            "refine_fit_points",
            "refine_smoothness",
        ];
        for (options, name) in bad.iter().zip(names) {
            match options.validate() {
                Err(Error::InvalidParameter(message)) => assert!(message.starts_with(name)),
                other => panic!("{name}: {other:?}"),
            }
        }
        assert!(SegmentationOptions::default().validate().is_ok());
    }
}
