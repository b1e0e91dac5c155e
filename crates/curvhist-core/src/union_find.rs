//! Disjoint sets (union-find) with path halving. The lower root wins every union, so the roots
//! do not depend on the order of the unions: results stay deterministic when the pairs come
//! from a parallel sort or a hash of any order.

/// Disjoint sets over `0..len`.
#[derive(Debug, Clone)]
pub struct UnionFind {
    parent: Vec<usize>,
}

impl UnionFind {
    /// `len` singletons.
    pub fn new(len: usize) -> UnionFind {
        UnionFind { parent: (0..len).collect() }
    }

    /// The root (smallest member reached) of `x`'s set.
    pub fn find(&mut self, mut x: usize) -> usize {
        while self.parent[x] != x {
            self.parent[x] = self.parent[self.parent[x]];
            x = self.parent[x];
        }
        x
    }

    /// Join the sets of `a` and `b`; the lower root becomes the root of both.
    pub fn union(&mut self, a: usize, b: usize) {
        let (root_a, root_b) = (self.find(a), self.find(b));
        self.parent[root_a.max(root_b)] = root_a.min(root_b);
    }

    /// The root of every element.
    pub fn roots(&mut self) -> Vec<usize> {
        (0..self.parent.len()).map(|x| self.find(x)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roots_are_the_smallest_member_whatever_the_order() {
        let pairs = [(4, 5), (5, 1), (2, 3), (3, 5)];
        let mut forward = UnionFind::new(7);
        pairs.iter().for_each(|&(a, b)| forward.union(a, b));
        let mut backward = UnionFind::new(7);
        pairs.iter().rev().for_each(|&(a, b)| backward.union(b, a));
        assert_eq!(forward.roots(), vec![0, 1, 1, 1, 1, 1, 6]);
        assert_eq!(backward.roots(), forward.roots());
    }
}
