//! Neighbour search against brute force on random mixed-size sets, periodic and not.

mod common;

use common::Lcg;
use mrisph::{NeighbourList, ParticleSet, PeriodicBox, Smoothing, SmoothingRule};

fn random_set(n: usize, seed: u64, periodic: bool) -> ParticleSet {
    let mut rng = Lcg(seed);
    let sizes = [0.02, 0.04, 0.05];
    let mut pos = Vec::new();
    let mut spacing = Vec::new();
    for _ in 0..n {
        pos.extend([rng.next(), rng.next() * 0.8]);
        spacing.push(sizes[(rng.next() * 3.0) as usize % 3]);
    }
    let mut p = ParticleSet::new();
    p.add(&pos, &spacing).unwrap();
    if periodic {
        p.set_periodic(Some(PeriodicBox::new([0.0, 0.0], [1.0, 0.8]).unwrap()));
    }
    p
}

fn brute_force(p: &ParticleSet, s: &Smoothing, rule: SmoothingRule, i: usize) -> Vec<usize> {
    (0..p.len())
        .filter(|&j| {
            let [dx, dy] = p.separation(i, j);
            j != i && (dx * dx + dy * dy).sqrt() < s.cutoff(rule, i, j)
        })
        .collect()
}

#[test]
fn cell_list_equals_brute_force() {
    for periodic in [false, true] {
        for seed in 1..4 {
            let p = random_set(700, seed, periodic);
            let s = Smoothing::new(p.spacing(), 1.3).unwrap();
            for rule in [SmoothingRule::Large, SmoothingRule::PairMean] {
                let mut nl = NeighbourList::new();
                nl.build(&p, &s, rule).unwrap();
                let mut pairs = 0;
                for i in 0..p.len() {
                    let mut found: Vec<usize> = nl.of(i).iter().map(|n| n.j).collect();
                    found.sort_unstable();
                    assert_eq!(
                        found,
                        brute_force(&p, &s, rule, i),
                        "particle {i}, periodic {periodic}, {rule:?}"
                    );
                    for n in nl.of(i) {
                        let [dx, dy] = p.separation(i, n.j);
                        assert_eq!((n.dx[0], n.dx[1]), (dx, dy));
                    }
                    pairs += found.len();
                }
                assert!(pairs > 10 * p.len(), "too few pairs to be a test: {pairs}");
            }
        }
    }
}

/// Pairs placed at 0.9999, 1 and 1.0001 times the cut-off, across the periodic boundary too.
#[test]
fn pairs_at_the_cut_off_radius() {
    let k = 1.3;
    let (d_i, d_j) = (0.02, 0.05);
    for periodic in [false, true] {
        for rule in [SmoothingRule::Large, SmoothingRule::PairMean] {
            for (factor, listed) in [(0.9999, true), (1.0, false), (1.0001, false)] {
                let cut = match rule {
                    SmoothingRule::Large => 2.0 * k * d_j,
                    SmoothingRule::PairMean => k * (d_i + d_j),
                };
                // Particle 0 near the right edge of the box, particle 1 across it when periodic.
                let x0 = if periodic { 0.99 } else { 0.3 };
                let x1 = if periodic {
                    x0 + factor * cut - 1.0
                } else {
                    x0 + factor * cut
                };
                let mut p = ParticleSet::new();
                p.add(&[x0, 0.5, x1, 0.5, 0.5, 0.1], &[d_i, d_j, d_j])
                    .unwrap();
                if periodic {
                    p.set_periodic(Some(PeriodicBox::new([0.0, 0.0], [1.0, 1.0]).unwrap()));
                }
                let s = Smoothing::new(p.spacing(), k).unwrap();
                let mut nl = NeighbourList::new();
                nl.build(&p, &s, rule).unwrap();
                // Across the periodic boundary r = cut is not exactly representable: there the
                // exact-boundary case must agree with the computed minimum-image distance.
                let [dx, dy] = p.separation(0, 1);
                let listed = if factor == 1.0 && periodic {
                    (dx * dx + dy * dy).sqrt() < cut
                } else {
                    listed
                };
                let has = nl.of(0).iter().any(|n| n.j == 1);
                assert_eq!(
                    has, listed,
                    "factor {factor}, {rule:?}, periodic {periodic}"
                );
                assert_eq!(nl.of(1).iter().any(|n| n.j == 0), listed);
            }
        }
    }
}

#[test]
fn rebuild_reuses_and_tracks_moved_particles() {
    let p = random_set(300, 9, true);
    let s = Smoothing::new(p.spacing(), 1.3).unwrap();
    let mut nl = NeighbourList::new();
    nl.build(&p, &s, SmoothingRule::PairMean).unwrap();
    let mut q = p.clone();
    {
        let (x, _) = q.positions_mut();
        for v in x.iter_mut() {
            *v += 0.37; // leaves the box: periodic images must be used
        }
    }
    nl.build(&q, &s, SmoothingRule::PairMean).unwrap();
    for i in 0..q.len() {
        let mut found: Vec<usize> = nl.of(i).iter().map(|n| n.j).collect();
        found.sort_unstable();
        assert_eq!(found, brute_force(&q, &s, SmoothingRule::PairMean, i));
    }
}
