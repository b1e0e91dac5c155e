//! Welding for the load-time repair ([`crate::repair`]): merge bit-identical vertices
//! ([`exact`]), then vertices closer than a share of the bounding-box diagonal ([`within`]).
//! Both keep the first occurrences in input order, so the result does not depend on the
//! thread count, and both look at the cancel flag every [`cancel::CHECK_INTERVAL`] vertices.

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
/// for each input vertex, the index of its distinct vertex.
pub(crate) fn exact(vertices: Vec<Vec3>) -> Result<(Vec<Vec3>, Vec<u32>)> {
    let mut table = DistinctVertices::with_capacity_for(vertices.len());
    let mut map = Vec::with_capacity(vertices.len());
    for (i, &point) in vertices.iter().enumerate() {
        cancel::check_every(i)?;
        map.push(table.index_of(point));
    }
    Ok((table.vertices, map))
}

/// The bit patterns of the coordinates, with `-0.0` taken as `0.0` so both weld together.
#[inline]
fn coordinate_bits(point: Vec3) -> [u64; 3] {
    point.map(|c| if c == 0.0 { 0 } else { c.to_bits() })
}

/// The distinct vertices seen so far, in order, found through an open-addressing hash table of
/// their indices (linear probing, kept at most half full).
struct DistinctVertices {
    vertices: Vec<Vec3>,
    slots: Vec<u32>,
}

impl DistinctVertices {
    fn with_capacity_for(expected: usize) -> Self {
        // A soup repeats each vertex about six times: start small and grow if needed.
        let slot_count = (expected / 2).max(16).next_power_of_two();
        DistinctVertices { vertices: Vec::new(), slots: vec![NONE; slot_count] }
    }

    /// The index of the vertex with the coordinates of `point`, appended if new.
    #[inline]
    fn index_of(&mut self, point: Vec3) -> u32 {
        let key = coordinate_bits(point);
        let mask = self.slots.len() - 1;
        let mut slot = hash_bits(key) as usize & mask;
        loop {
            match self.slots[slot] {
                NONE => return self.insert(point, slot),
                index if coordinate_bits(self.vertices[index as usize]) == key => return index,
                _ => slot = (slot + 1) & mask,
            }
        }
    }

    fn insert(&mut self, point: Vec3, free_slot: usize) -> u32 {
        let index = self.vertices.len() as u32;
        self.vertices.push(point);
        self.slots[free_slot] = index;
        if 2 * self.vertices.len() > self.slots.len() {
            self.rebuild_slots(2 * self.slots.len());
        }
        index
    }

    fn rebuild_slots(&mut self, slot_count: usize) {
        let mask = slot_count - 1;
        self.slots = vec![NONE; slot_count];
        for (index, &point) in self.vertices.iter().enumerate() {
            let mut slot = hash_bits(coordinate_bits(point)) as usize & mask;
            while self.slots[slot] != NONE {
                slot = (slot + 1) & mask;
            }
            self.slots[slot] = index as u32;
        }
    }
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
