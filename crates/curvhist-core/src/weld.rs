//! Welding for the load-time repair ([`crate::repair`]): merge bit-identical vertices
//! ([`exact`]), then vertices closer than a share of the bounding-box diagonal ([`within`]).
//!
//! Both keep the first occurrences in input order, so the result does not depend on the
//! thread count, and both look at the cancel flag every [`cancel::CHECK_INTERVAL`] vertices.
//! Their parallel parts sort with a total order (ties broken by the vertex index).

use rayon::prelude::*;

use crate::cancel;
use crate::error::Result;
use crate::vec3;
use crate::Vec3;

/// An empty slot of a hash table, the end of a chain.
const NONE: u32 = u32::MAX;

// ---------------------------------------------------------------------------------------------
// Weld
// ---------------------------------------------------------------------------------------------

/// Merge bit-identical vertices. Returns the distinct vertices in order of first occurrence and,
/// for each input vertex, the index of its distinct vertex. A parallel sort of the coordinate
/// bits puts equal vertices next to each other, their first occurrence at the head of the run.
pub(crate) fn exact(vertices: Vec<Vec3>) -> Result<(Vec<Vec3>, Vec<u32>)> {
    let mut keyed: Vec<([u64; 3], u32)> = vertices
        .par_iter()
        .enumerate()
        .map(|(i, &point)| (coordinate_bits(point), i as u32))
        .collect();
    keyed.par_sort_unstable();
    cancel::check()?;
    // The first occurrence of every coordinate triple heads its run of equal keys.
    let mut first = vec![0u32; vertices.len()];
    for run in keyed.chunk_by(|a, b| a.0 == b.0) {
        run.iter().for_each(|&(_, i)| first[i as usize] = run[0].1);
    }
    drop(keyed);
    number_in_input_order(vertices, first)
}

/// Whether no two vertices lie within `relative_tolerance` of the bounding-box diagonal (0:
/// none is bit-identical to another), proved by one sweep ([`has_close_pair`]): both welds
/// would then keep every vertex where it is, so they can be skipped. Tried only when the faces
/// share their corners (fewer vertices than faces, as in a PLY or OBJ file): in a triangle
/// soup every corner has copies and the sweep's sort would be spent for nothing. `false`
/// means "not proved", never "some are close".
pub(crate) fn proved_apart(
    vertices: &[Vec3],
    faces: &[[u32; 3]],
    relative_tolerance: f64,
) -> Result<bool> {
    if vertices.len() >= faces.len() {
        return Ok(false);
    }
    let tolerance = relative_tolerance * vec3::bounding_box_diagonal(vertices);
    if !tolerance.is_finite() {
        return Ok(false);
    }
    Ok(!has_close_pair(vertices, tolerance)?)
}

/// Turn `representative[i]` (the earliest vertex `i` merges into, `i` itself when kept) into
/// the kept vertices in input order and each vertex's index among them.
fn number_in_input_order(
    vertices: Vec<Vec3>,
    mut representative: Vec<u32>,
) -> Result<(Vec<Vec3>, Vec<u32>)> {
    let mut kept = Vec::new();
    for i in 0..vertices.len() {
        cancel::check_every(i)?;
        let earliest = representative[i] as usize;
        representative[i] = if earliest == i {
            kept.push(vertices[i]);
            kept.len() as u32 - 1
        } else {
            representative[earliest] // earliest < i: already renumbered
        };
    }
    Ok((kept, representative))
}

/// The bit patterns of the coordinates, with `-0.0` taken as `0.0` so both weld together.
#[inline]
fn coordinate_bits(point: Vec3) -> [u64; 3] {
    point.map(|c| if c == 0.0 { 0 } else { c.to_bits() })
}

/// A well-mixed 64-bit hash of three coordinate bit patterns (splitmix64 finalizer per word).
#[inline]
fn hash_bits(key: [u64; 3]) -> u64 {
    fn mix(mut x: u64) -> u64 {
        x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        x ^ (x >> 31)
    }
    mix(mix(mix(key[0]) ^ key[1]) ^ key[2])
}

// ---------------------------------------------------------------------------------------------
// Weld within a tolerance
// ---------------------------------------------------------------------------------------------

/// Merge vertices closer than `relative_tolerance` times the bounding-box diagonal. Returns the
/// kept vertices (in input order) and, for each input vertex, its kept vertex.
///
/// Each vertex, in input order, goes to the lowest-index earlier kept vertex within the
/// tolerance, or is kept itself. On a scan no two vertices are that close (the default
/// tolerance is far below any vertex spacing): a parallel sweep ([`has_close_pair`]) proves
/// it and the vertices come back unchanged; otherwise the sequential rule runs:
///
/// Kept vertices are filed in a grid of cubes of side `4 * tolerance`; a vertex looks only in
/// the cubes its tolerance ball touches (1 to 8, about 2 on average), so the cost is linear.
/// Among the kept vertices within the tolerance the lowest index wins, whatever the order in
/// which the cubes are visited.
pub(crate) fn within(
    vertices: Vec<Vec3>,
    relative_tolerance: f64,
) -> Result<(Vec<Vec3>, Vec<u32>)> {
    let tolerance = relative_tolerance * vec3::bounding_box_diagonal(&vertices);
    if tolerance <= 0.0 || !tolerance.is_finite() {
        let identity = (0..vertices.len() as u32).collect();
        return Ok((vertices, identity));
    }
    if !has_close_pair(&vertices, tolerance)? {
        let identity = (0..vertices.len() as u32).collect();
        return Ok((vertices, identity));
    }
    let mut grid = CellGrid::new(4.0 * tolerance, vertices.len());
    let mut kept: Vec<Vec3> = Vec::new();
    let mut map = Vec::with_capacity(vertices.len());
    for (i, &point) in vertices.iter().enumerate() {
        cancel::check_every(i)?;
        let index = match grid.nearest_within(&kept, point, tolerance) {
            Some(existing) => existing,
            None => {
                kept.push(point);
                grid.insert(point, kept.len() as u32 - 1);
                kept.len() as u32 - 1
            }
        };
        map.push(index);
    }
    Ok((kept, map))
}

/// Kept vertices by grid cube: an open-addressing table from cube coordinates to the first
/// vertex filed there, and a chain (`next`) through the others of the same cube.
struct CellGrid {
    cell: f64,
    keys: Vec<[i64; 3]>,
    heads: Vec<u32>,
    next: Vec<u32>,
    used: usize,
}

impl CellGrid {
    fn new(cell: f64, expected: usize) -> Self {
        let slot_count = (2 * expected).max(16).next_power_of_two();
        CellGrid {
            cell,
            keys: vec![[0; 3]; slot_count],
            heads: vec![NONE; slot_count],
            next: Vec::new(),
            used: 0,
        }
    }

    /// The cube of one coordinate (saturating: far-away points share the extreme cubes, which
    /// costs time, never correctness, since distances are checked exactly).
    fn cube(&self, coordinate: f64) -> i64 {
        (coordinate / self.cell).floor() as i64
    }

    fn slot(&self, key: [i64; 3]) -> usize {
        let mask = self.heads.len() - 1;
        let mut slot = hash_bits(key.map(|k| k as u64)) as usize & mask;
        while self.heads[slot] != NONE && self.keys[slot] != key {
            slot = (slot + 1) & mask;
        }
        slot
    }

    fn insert(&mut self, point: Vec3, index: u32) {
        let key = point.map(|c| self.cube(c));
        let slot = self.slot(key);
        if self.heads[slot] == NONE {
            self.keys[slot] = key;
            self.used += 1;
        }
        self.next.push(self.heads[slot]);
        self.heads[slot] = index;
        if 2 * self.used > self.heads.len() {
            self.grow();
        }
    }

    fn grow(&mut self) {
        let old_keys = std::mem::take(&mut self.keys);
        let old_heads = std::mem::take(&mut self.heads);
        self.keys = vec![[0; 3]; 2 * old_heads.len()];
        self.heads = vec![NONE; 2 * old_heads.len()];
        for (key, head) in old_keys.into_iter().zip(old_heads) {
            if head != NONE {
                let slot = self.slot(key);
                self.keys[slot] = key;
                self.heads[slot] = head;
            }
        }
    }

    /// The lowest-index kept vertex within `tolerance` of `point`, if any.
    fn nearest_within(&self, kept: &[Vec3], point: Vec3, tolerance: f64) -> Option<u32> {
        let low = point.map(|c| self.cube(c - tolerance));
        let high = point.map(|c| self.cube(c + tolerance));
        let mut best: Option<u32> = None;
        for x in low[0]..=high[0] {
            for y in low[1]..=high[1] {
                for z in low[2]..=high[2] {
                    let slot = self.slot([x, y, z]);
                    let mut candidate = self.heads[slot];
                    while candidate != NONE {
                        let offset = vec3::sub(kept[candidate as usize], point);
                        if vec3::dot(offset, offset) <= tolerance * tolerance {
                            best = Some(best.map_or(candidate, |b| b.min(candidate)));
                        }
                        candidate = self.next[candidate as usize];
                    }
                }
            }
        }
        best
    }
}

/// Successors in x order a vertex compares itself with before [`has_close_pair`] gives up and
/// answers "maybe" (many vertices with nearly the same x, e.g. a CAD mesh's axis-aligned
/// planes): the sequential weld then decides, so the answer is never wrong, only slower.
const SWEEP_WINDOW: usize = 32;

/// Whether two vertices may lie within `tolerance` of each other: `false` proves that none
/// do. The vertices are sorted by x (parallel sort, ties by index); each is compared with
/// its successors until their x differs by more than the tolerance.
fn has_close_pair(vertices: &[Vec3], tolerance: f64) -> Result<bool> {
    let mut by_x: Vec<(f64, u32)> =
        vertices.par_iter().enumerate().map(|(i, p)| (p[0], i as u32)).collect();
    by_x.par_sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    cancel::check()?;
    let close_to_next = |start: usize| {
        let (x, i) = by_x[start];
        let point = vertices[i as usize];
        let successors = &by_x[start + 1..];
        for (count, &(other_x, j)) in successors.iter().enumerate() {
            if other_x - x > tolerance {
                return false;
            }
            let offset = vec3::sub(vertices[j as usize], point);
            if count == SWEEP_WINDOW || vec3::dot(offset, offset) <= tolerance * tolerance {
                return true;
            }
        }
        false
    };
    let found = (0..by_x.len())
        .into_par_iter()
        .with_min_len(cancel::CHECK_INTERVAL)
        .any(|start| !cancel::is_requested() && close_to_next(start));
    cancel::check()?;
    Ok(found)
}
