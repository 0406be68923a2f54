//! One score for a controller across a family's tiers (the base scenario and its tiers), so that
//! "which controller is best on ThreePoints-FreeCamera" has one answer beside the per-tier ones.

use super::aggregate::{Interval, wilson_rate};

/// The score of runs on every tier of a family, given each tier's (successes, episodes): the
/// mean of the tiers' success rates, every tier weighted alike (Meta-World's mean over tasks),
/// with Wilson's 95% interval of that mean read as a rate over T × min(n) episodes. When every
/// tier ran as many episodes, that is the pooled rate's own interval (conservative, as the tiers'
/// rates differ); a tier of fewer episodes widens it. None without a tier or an episode.
pub fn family_score(tiers: &[(usize, usize)]) -> Option<(f64, Interval)> {
    let fewest = tiers.iter().map(|&(_, n)| n).min()?;
    if fewest == 0 {
        return None;
    }
    let score = tiers.iter().map(|&(k, n)| k as f64 / n as f64).sum::<f64>() / tiers.len() as f64;
    Some((score, wilson_rate(score, (tiers.len() * fewest) as f64)))
}

#[cfg(test)]
mod tests {
    use super::family_score;
    use crate::eval::wilson;

    #[test]
    fn equal_suites_score_their_pooled_rate_with_its_interval() {
        let (score, ci) = family_score(&[(100, 100), (62, 100), (31, 100), (7, 100)]).unwrap();
        assert!((score - 0.5).abs() < 1e-15);
        assert_eq!(ci, wilson(200, 400));
    }

    #[test]
    fn tiers_weigh_alike_and_a_short_suite_widens_the_interval() {
        // 10/10 and 0/100: the mean of the rates (0.5), not the pooled rate (10/110).
        let (score, ci) = family_score(&[(10, 10), (0, 100)]).unwrap();
        assert!((score - 0.5).abs() < 1e-15);
        assert_eq!(ci, wilson(10, 20));
        let (_, long) = family_score(&[(100, 100), (0, 100)]).unwrap();
        assert!(ci.high - ci.low > long.high - long.low);
    }

    #[test]
    fn no_tier_or_an_empty_one_has_no_score() {
        assert_eq!(family_score(&[]), None);
        assert_eq!(family_score(&[(1, 1), (0, 0)]), None);
    }
}
