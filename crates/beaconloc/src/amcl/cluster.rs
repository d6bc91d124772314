//! The pose AMCL publishes: the weighted mean of the heaviest cluster.
//!
//! Particles are put into the KLD histogram's bins (0.5 m, 0.5 m, 10
//! degrees by default); bins that touch (the 26 neighbours in (x, y,
//! heading), heading wrapping at +-pi) form a cluster; the cluster with the
//! largest total weight gives the pose (weighted mean, circular mean
//! heading) and its spread. With two rooms that look alike, the particles
//! form two clusters and the pose is the heavier one, not the midpoint of
//! the wall between them.
//!
//! Reference: nav2_amcl `pf_kdtree.c` (`pf_kdtree_cluster`) and `pf.c`
//! (`pf_cluster_stats`); `amcl_node.cpp` publishes the heaviest cluster's
//! mean ("max weight hypothesis").

use std::collections::HashMap;
use std::hash::BuildHasherDefault;

use super::kld::{Binning, KeyHasher};
use crate::pf::Particles;
use crate::{wrap_angle, Cov2, Pose2};

/// AMCL's estimate: the heaviest cluster's weighted mean and spread.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AmclEstimate {
    /// The pose.
    pub pose: Pose2,
    /// Weighted covariance of the cluster's positions about the pose, m^2.
    pub covariance: Cov2,
    /// Weighted mean squared heading difference from the pose's heading
    /// within the cluster, rad^2.
    pub var_theta: f64,
    /// Total normalized weight of the cluster, in (0, 1].
    pub cluster_weight: f64,
    /// Number of clusters in the set.
    pub n_clusters: usize,
    /// Particles in the cluster.
    pub cluster_particles: usize,
}

/// Reused buffers of the clustering.
#[derive(Debug, Clone, Default)]
pub(crate) struct Clusterer {
    bin_of_key: HashMap<u64, u32, BuildHasherDefault<KeyHasher>>,
    bin_coords: Vec<(i64, i64, i64)>,
    bin_weight: Vec<f64>,
    bin_label: Vec<u32>,
    particle_bin: Vec<u32>,
    parent: Vec<u32>,
    /// Scratch: the label of each union-find root.
    stack: Vec<u32>,
    cluster_weight: Vec<f64>,
}

/// The 13 neighbour offsets that are lexicographically positive.
const FORWARD: [(i64, i64, i64); 13] = [
    (0, 0, 1),
    (0, 1, -1),
    (0, 1, 0),
    (0, 1, 1),
    (1, -1, -1),
    (1, -1, 0),
    (1, -1, 1),
    (1, 0, -1),
    (1, 0, 0),
    (1, 0, 1),
    (1, 1, -1),
    (1, 1, 0),
    (1, 1, 1),
];

/// Union-find root of `i`, halving the path on the way.
fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let g = parent[parent[i as usize] as usize];
        parent[i as usize] = g;
        i = g;
    }
    i
}

impl Clusterer {
    /// The heaviest cluster's estimate from `p` with normalized weights `w`
    /// (`w.len() == p.len()`); the zero estimate for an empty set.
    pub(crate) fn estimate(&mut self, p: &Particles, w: &[f64], bins: &Binning) -> AmclEstimate {
        let n = p.len().min(w.len());
        if n == 0 {
            return AmclEstimate::default();
        }
        self.bin_of_key.clear();
        self.bin_coords.clear();
        self.bin_weight.clear();
        self.particle_bin.clear();
        for (i, &wi) in w[..n].iter().enumerate() {
            let c = bins.coords(p.x[i], p.y[i], p.theta[i]);
            let next = self.bin_coords.len() as u32;
            let b = *self.bin_of_key.entry(bins.pack(c)).or_insert(next);
            if b == next {
                self.bin_coords.push(c);
                self.bin_weight.push(0.0);
            }
            self.bin_weight[b as usize] += wi;
            self.particle_bin.push(b);
        }
        // Connected components by union-find: each unordered pair of
        // touching bins is linked once, from the bin it is a
        // lexicographically positive offset of (13 of the 26 neighbours).
        let nb = self.bin_coords.len();
        self.parent.clear();
        self.parent.extend(0..nb as u32);
        for b in 0..nb {
            let (x, y, t) = self.bin_coords[b];
            for &(dx, dy, dt) in &FORWARD {
                if let Some(&nbr) = self.bin_of_key.get(&bins.pack((x + dx, y + dy, t + dt))) {
                    let (ra, rb) = (find(&mut self.parent, b as u32), find(&mut self.parent, nbr));
                    if ra != rb {
                        // Smaller index as root: deterministic labels.
                        let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
                        self.parent[hi as usize] = lo;
                    }
                }
            }
        }
        self.bin_label.clear();
        self.bin_label.resize(nb, u32::MAX);
        self.cluster_weight.clear();
        let mut root_label = std::mem::take(&mut self.stack);
        root_label.clear();
        root_label.resize(nb, u32::MAX);
        for b in 0..nb {
            let r = find(&mut self.parent, b as u32) as usize;
            if root_label[r] == u32::MAX {
                root_label[r] = self.cluster_weight.len() as u32;
                self.cluster_weight.push(0.0);
            }
            let label = root_label[r];
            self.bin_label[b] = label;
            self.cluster_weight[label as usize] += self.bin_weight[b];
        }
        self.stack = root_label;
        let (best, best_w) = self
            .cluster_weight
            .iter()
            .enumerate()
            .fold((0usize, f64::NEG_INFINITY), |(bi, bw), (i, &cw)| if cw > bw { (i, cw) } else { (bi, bw) });
        let best = best as u32;
        let in_best = |i: usize| self.bin_label[self.particle_bin[i] as usize] == best;
        // All-zero weights (never produced by the filter): unweighted.
        let degenerate = !(best_w > 0.0 && best_w.is_finite());
        let wt = |i: usize| if degenerate { 1.0 } else { w[i] };
        let (mut sw, mut sx, mut sy, mut ss, mut sc, mut count) = (0.0, 0.0, 0.0, 0.0, 0.0, 0usize);
        for i in (0..n).filter(|&i| in_best(i)) {
            let wi = wt(i);
            sw += wi;
            sx += wi * p.x[i];
            sy += wi * p.y[i];
            let (s, c) = p.theta[i].sin_cos();
            ss += wi * s;
            sc += wi * c;
            count += 1;
        }
        let (mx, my, mt) = (sx / sw, sy / sw, ss.atan2(sc));
        let (mut xx, mut yy, mut xy, mut tt) = (0.0, 0.0, 0.0, 0.0);
        for i in (0..n).filter(|&i| in_best(i)) {
            let wi = wt(i) / sw;
            let (dx, dy) = (p.x[i] - mx, p.y[i] - my);
            let dt = wrap_angle(p.theta[i] - mt);
            xx += wi * dx * dx;
            yy += wi * dy * dy;
            xy += wi * dx * dy;
            tt += wi * dt * dt;
        }
        AmclEstimate {
            pose: Pose2::new(mx, my, mt),
            covariance: Cov2 { xx, yy, xy },
            var_theta: tt,
            cluster_weight: best_w.max(0.0),
            n_clusters: self.cluster_weight.len(),
            cluster_particles: count,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(pts: &[(f64, f64, f64)]) -> (Particles, Vec<f64>) {
        let mut p = Particles::with_len(pts.len());
        for (i, &(x, y, t)) in pts.iter().enumerate() {
            p.x[i] = x;
            p.y[i] = y;
            p.theta[i] = t;
        }
        let w = vec![1.0 / pts.len() as f64; pts.len()];
        (p, w)
    }

    #[test]
    fn the_heavier_of_two_clouds_wins() {
        let bins = Binning::new(0.5, 10f64.to_radians());
        // 3 particles near (1, 1), 2 near (5, 1): two clusters.
        let (p, w) = set(&[(1.0, 1.0, 0.1), (1.2, 1.1, 0.1), (1.4, 0.9, 0.12), (5.0, 1.0, 0.0), (5.1, 1.0, 0.0)]);
        let mut c = Clusterer::default();
        let e = c.estimate(&p, &w, &bins);
        assert_eq!(e.n_clusters, 2);
        assert_eq!(e.cluster_particles, 3);
        assert!((e.cluster_weight - 0.6).abs() < 1e-12);
        assert!((e.pose.x - 1.2).abs() < 1e-12 && (e.pose.y - 1.0).abs() < 1e-12);
        // Weights decide, not counts.
        let w2 = [0.1, 0.1, 0.1, 0.35, 0.35];
        let e = c.estimate(&p, &w2, &bins);
        assert!((e.pose.x - 5.05).abs() < 1e-12, "{e:?}");
    }

    #[test]
    fn a_chain_of_touching_bins_is_one_cluster_across_the_heading_wrap() {
        let bins = Binning::new(0.5, 10f64.to_radians());
        // x steps of 0.4 m (neighbouring bins), headings on both sides of pi.
        let pi = std::f64::consts::PI;
        let (p, w) = set(&[(0.1, 0.1, pi - 0.01), (0.5, 0.1, -pi + 0.01), (0.9, 0.3, pi - 0.02), (1.3, 0.6, -pi + 0.02)]);
        let e = Clusterer::default().estimate(&p, &w, &bins);
        assert_eq!(e.n_clusters, 1, "{e:?}");
        assert!((e.pose.theta.abs() - pi).abs() < 0.02, "{e:?}");
        assert!(e.var_theta < 1e-3);
        assert_eq!(Clusterer::default().estimate(&Particles::with_len(0), &[], &bins), AmclEstimate::default());
    }
}
