//! What every stage of the segmentation (Section 4.1) reads about the surface, measured once:
//! the segmentation curvature averaged on each face, the face normals, and the angles between
//! adjacent face normals that separate smooth edges from creases, each set from the angles
//! measured on the mesh (a floor plus a multiple of their median or lower quartile, the noise
//! floor), so that they hold at every noise level and on CAD tessellations alike.

use rayon::prelude::*;

use crate::mesh::Mesh;
use crate::topology::Topology;
use crate::vec3::dot;
use crate::Vec3;

/// Smooth-edge angles: a floor plus a multiple of the median angle between adjacent face
/// normals (the noise floor), at most 80 degrees. The loose one (20 + 4 x median) decides
/// whether a candidate region or a border holds a crease: it must not fire on noise. The tight
/// one (10 + 3 x median) bounds the first hand-back pass and finds narrow primitives between
/// creases: it must catch 45-degree chamfers at noise 0.05 (measured on the synthetic set:
/// inside a primitive 99% of the angles are under 17 degrees there, across a chamfer's border
/// 95% are over 34).
const LOOSE_SMOOTH_ANGLE: (f64, f64) = (20.0, 4.0);
const TIGHT_SMOOTH_ANGLE: (f64, f64) = (10.0, 3.0);

/// The crease angle of the crease split: `20 deg + 8 x` the lower quartile of the angles
/// between adjacent face normals, at most 80 degrees. On a noisy mesh it is the loose smooth
/// angle (the quartile is 0.47 of the median on the synthetic set at every noise level, so
/// 8 x quartile = 4 x median); on a CAD tessellation, whose planes give exact zeros but whose
/// curved faces give facet angles of 2-8 degrees (the median), the quartile is 0 and the
/// crease angle 20 degrees: the 35-45 degree creases of a chamfered part stay creases.
const CREASE_ANGLE: (f64, f64) = (20.0, 8.0);

/// The mesh with its per-face measurements.
pub(super) struct Surface<'a> {
    pub mesh: &'a Mesh,
    pub topology: &'a Topology,
    /// Mean segmentation curvature of each face's three vertices.
    pub face_values: Vec<f64>,
    pub face_normals: Vec<Vec3>,
    /// Cosine of the loose smooth angle ([`LOOSE_SMOOTH_ANGLE`]): the crease test of regions
    /// and borders.
    pub smooth_cos: f64,
    /// Cosine of the tight smooth angle ([`TIGHT_SMOOTH_ANGLE`]): the bounded hand-back and
    /// the narrow primitives between creases.
    pub tight_cos: f64,
    /// Cosine of the crease angle ([`CREASE_ANGLE`]) of the crease split.
    pub crease_cos: f64,
}

impl<'a> Surface<'a> {
    /// Face values of the per-vertex `values`, face normals and the three angles.
    pub fn measure(mesh: &'a Mesh, topology: &'a Topology, values: &[f64]) -> Self {
        let face_values: Vec<f64> = mesh
            .faces()
            .par_iter()
            .map(|f| f.iter().map(|&v| values[v as usize]).sum::<f64>() / 3.0)
            .collect();
        let face_normals = crate::normals::face_normals(mesh);
        let mut angles = adjacent_normal_angles(&face_normals, topology);
        let median = angle_quantile(&mut angles, 0.5);
        let quartile = angle_quantile(&mut angles, 0.25);
        let smooth_cos = angle_cosine(LOOSE_SMOOTH_ANGLE, median);
        let tight_cos = angle_cosine(TIGHT_SMOOTH_ANGLE, median);
        let crease_cos = angle_cosine(CREASE_ANGLE, quartile);
        Surface { mesh, topology, face_values, face_normals, smooth_cos, tight_cos, crease_cos }
    }

    /// Cosine of the angle between the normals of faces `f` and `g` (NaN if one is undefined).
    pub fn normal_cosine(&self, f: usize, g: usize) -> f64 {
        dot(self.face_normals[f], self.face_normals[g])
    }
}

/// The angle (radians) between each face's normal and its first neighbour's, where both are
/// defined (one angle a face, in face order; in parallel, the same whatever the thread count).
fn adjacent_normal_angles(face_normals: &[Vec3], topology: &Topology) -> Vec<f64> {
    (0..face_normals.len())
        .into_par_iter()
        .with_min_len(1 << 14)
        .filter_map(|f| {
            let g = *topology.face_neighbors.row(f).first()? as usize;
            let c = dot(face_normals[f], face_normals[g]);
            c.is_finite().then(|| c.clamp(-1.0, 1.0).acos())
        })
        .collect()
}

/// The `quantile` of `angles` (the element of rank `floor(n x quantile)` in total order; it
/// reorders `angles`), `None` for no angle.
fn angle_quantile(angles: &mut [f64], quantile: f64) -> Option<f64> {
    let last = angles.len().checked_sub(1)?;
    let rank = ((angles.len() as f64 * quantile) as usize).min(last);
    let (_, value, _) = angles.select_nth_unstable_by(rank, f64::total_cmp);
    Some(*value)
}

/// `floor_degrees + factor x` the measured angle (the floor alone without one), at most 80
/// degrees, as a cosine.
fn angle_cosine((floor_degrees, factor): (f64, f64), measured: Option<f64>) -> f64 {
    let Some(measured) = measured else {
        return floor_degrees.to_radians().cos();
    };
    (floor_degrees.to_radians() + factor * measured).min(80f64.to_radians()).cos()
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    /// Two triangles meeting along the x axis at `degrees` between their normals.
    pub(in crate::segmentation) fn hinge(degrees: f64) -> Mesh {
        let (s, c) = degrees.to_radians().sin_cos();
        let vertices = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, 1.0, 0.0], [0.5, -c, s]];
        Mesh::new(vertices, vec![[0, 1, 2], [1, 0, 3]]).unwrap()
    }

    fn measure(degrees: f64) -> (f64, f64, f64, f64) {
        let mesh = hinge(degrees);
        let topology = Topology::build(&mesh);
        let surface = Surface::measure(&mesh, &topology, &[0.0; 4]);
        let measured = surface.normal_cosine(0, 1).acos().to_degrees();
        (measured, surface.smooth_cos, surface.tight_cos, surface.crease_cos)
    }

    fn cos(degrees: f64) -> f64 {
        degrees.to_radians().cos()
    }

    #[test]
    fn a_flat_mesh_gets_the_floor_angles() {
        let (_, smooth, tight, crease) = measure(0.0);
        assert!((smooth - cos(20.0)).abs() < 1e-12);
        assert!((tight - cos(10.0)).abs() < 1e-12);
        assert!((crease - cos(20.0)).abs() < 1e-12);
    }

    #[test]
    fn the_angles_add_multiples_of_the_measured_angle() {
        let (measured, smooth, tight, crease) = measure(2.0);
        assert!((measured - 2.0).abs() < 1e-9);
        assert!((smooth - cos(20.0 + 4.0 * measured)).abs() < 1e-9);
        assert!((tight - cos(10.0 + 3.0 * measured)).abs() < 1e-9);
        assert!((crease - cos(20.0 + 8.0 * measured)).abs() < 1e-9);
    }

    #[test]
    fn the_angles_stop_at_80_degrees() {
        let (_, smooth, tight, crease) = measure(30.0);
        for c in [smooth, tight, crease] {
            assert!((c - cos(80.0)).abs() < 1e-12);
        }
    }
}
