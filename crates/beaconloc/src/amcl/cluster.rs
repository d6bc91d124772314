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
    stack: Vec<u32>,
    cluster_weight: Vec<f64>,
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
        // Connected components by depth-first search over touching bins.
        let nb = self.bin_coords.len();
        self.bin_label.clear();
        self.bin_label.resize(nb, u32::MAX);
        self.cluster_weight.clear();
        for start in 0..nb {
            if self.bin_label[start] != u32::MAX {
                continue;
            }
            let label = self.cluster_weight.len() as u32;
            self.cluster_weight.push(0.0);
            self.bin_label[start] = label;
            self.stack.clear();
            self.stack.push(start as u32);
            while let Some(b) = self.stack.pop() {
                self.cluster_weight[label as usize] += self.bin_weight[b as usize];
                let (x, y, t) = self.bin_coords[b as usize];
                for dx in -1..=1 {
                    for dy in -1..=1 {
                        for dt in -1..=1 {
                            if dx == 0 && dy == 0 && dt == 0 {
                                continue;
                            }
                            let key = bins.pack((x + dx, y + dy, t + dt));
                            if let Some(&nbr) = self.bin_of_key.get(&key) {
                                if self.bin_label[nbr as usize] == u32::MAX {
                                    self.bin_label[nbr as usize] = label;
                                    self.stack.push(nbr);
                                }
                            }
                        }
                    }
                }
            }
        }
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
