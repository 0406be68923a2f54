//! A controller's robustness envelope: how far each error of a real loop may go, alone, before
//! the controller keeps less than `KEPT` success. Every grid point runs the base id's public
//! seeds, so each starts from the same certified starts (the errors draw nothing at reset).

use super::aggregate::{Interval, wilson};
use super::runner::{MakeController, ScoredEpisode, evaluate};
use crate::episode::EnvError;
use crate::scenario::{Axis, EnvSpec, KEPT, Point};
use serde::{Deserialize, Serialize};

/// What a run stores as its envelope point: `base` for the base scenario (zero on every axis),
/// else the point's name.
pub fn point_key(point: &Point) -> String {
    match point.magnitude == 0.0 {
        true => "base".into(),
        false => point.name(),
    }
}

/// A stored point's name (`point_key`) back as a point; `base` is zero (on the first axis).
pub fn point_of_key(key: &str) -> Result<Point, String> {
    match key {
        "base" => Ok(Point {
            axis: Axis::ALL[0],
            magnitude: 0.0,
        }),
        name => Point::parse(name),
    }
}

/// The spec of a stored point (`point_key`) of `base`.
pub fn spec_at(base: &EnvSpec, key: &str) -> Result<EnvSpec, String> {
    point_of_key(key)?.apply(base).map_err(|e| e.to_string())
}

/// The points a run of `axes` evaluates: the base once, then each axis's other magnitudes.
pub fn points_of(axes: &[Axis]) -> Vec<Point> {
    let mut points = vec![Point {
        axis: axes.first().copied().unwrap_or(Axis::Latency),
        magnitude: 0.0,
    }];
    points.extend(Point::grid(axes).into_iter().filter(|p| p.magnitude != 0.0));
    points
}

/// Every point of `axes` on `base` with one controller: the spec of each and its episodes, as
/// `evaluate` runs them.
pub fn run_points(
    base: &EnvSpec,
    axes: &[Axis],
    seeds: &[u64],
    make: &MakeController,
    parallel: bool,
    keep_actions: bool,
    done: &(dyn Fn() + Sync),
) -> Result<Vec<(Point, EnvSpec, Vec<ScoredEpisode>)>, EnvError> {
    points_of(axes)
        .into_iter()
        .map(|p| {
            let spec = p.apply(base)?;
            let results = evaluate(&spec, seeds, make, parallel, keep_actions, done)?;
            Ok((p, spec, results))
        })
        .collect()
}

/// The envelope of every axis of `axes` that has a point run beyond zero, from each point's
/// successes out of its episodes (the base point serves every axis), in `axes`' order.
pub fn axis_envelopes(axes: &[Axis], scores: &[(Point, usize, usize)]) -> Vec<AxisEnvelope> {
    axes.iter()
        .filter(|&&a| scores.iter().any(|(p, _, _)| p.axis == a && p.magnitude != 0.0))
        .map(|&axis| {
            let points = scores
                .iter()
                .filter(|(p, _, _)| p.magnitude == 0.0 || p.axis == axis)
                .map(|(p, k, n)| PointScore::new(p.magnitude, *k, *n))
                .collect();
            AxisEnvelope::of(axis, points)
        })
        .collect()
}

/// One grid point's score.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct PointScore {
    /// In the axis's unit.
    pub magnitude: f64,
    pub successes: usize,
    pub episodes: usize,
    pub success_rate: f64,
    /// Wilson's 95% interval.
    pub success_rate_ci: Interval,
}

impl PointScore {
    pub fn new(magnitude: f64, successes: usize, episodes: usize) -> Self {
        Self {
            magnitude,
            successes,
            episodes,
            success_rate: if episodes == 0 {
                0.0
            } else {
                successes as f64 / episodes as f64
            },
            success_rate_ci: wilson(successes, episodes),
        }
    }
}

/// How far one side of an axis reaches from zero.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct Reach {
    /// The largest magnitude up to which every grid point from zero keeps at least 90%
    /// success; None when zero itself does not (an empty envelope).
    pub largest: Option<f64>,
    /// The same, read from each point's Wilson lower bound: how far it surely reaches.
    pub low: Option<f64>,
    /// ... and from each point's upper bound: past the grid point after it, it surely fails.
    /// The end of the grid when no point rules it out.
    pub high: Option<f64>,
}

impl Reach {
    /// From the scores of one side's points, zero first, outwards.
    fn of(outwards: &[&PointScore]) -> Self {
        let last_kept =
            |kept: &dyn Fn(&PointScore) -> bool| outwards.iter().take_while(|p| kept(p)).last().map(|p| p.magnitude);
        Self {
            largest: last_kept(&|p| p.success_rate >= KEPT),
            low: last_kept(&|p| p.success_rate_ci.low >= KEPT),
            high: last_kept(&|p| p.success_rate_ci.high >= KEPT),
        }
    }
}

/// An axis's envelope: its grid's scores and how far they reach.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
pub struct AxisEnvelope {
    pub axis: Axis,
    pub unit: String,
    /// In the grid's order; a point not run is left out, and the reach stops before it.
    pub points: Vec<PointScore>,
    /// Towards positive magnitudes.
    pub reach: Reach,
    /// Towards negative ones, on an axis that has them (depth).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reach_below: Option<Reach>,
    /// The reach in words, as the board shows it (`text`).
    pub label: String,
}

impl AxisEnvelope {
    /// From the scores of the points run (any order, zero included if it was run).
    pub fn of(axis: Axis, mut points: Vec<PointScore>) -> Self {
        points.sort_by(|a, b| a.magnitude.total_cmp(&b.magnitude));
        // A side reads the grid outwards and stops at the first point not run.
        let side = |grid: Vec<f64>| -> Reach {
            let run: Vec<&PointScore> = grid
                .iter()
                .map_while(|m| points.iter().find(|p| p.magnitude == *m))
                .collect();
            Reach::of(&run)
        };
        let grid = axis.grid();
        let above: Vec<f64> = grid.iter().copied().filter(|m| *m >= 0.0).collect();
        let below: Vec<f64> = grid.iter().rev().copied().filter(|m| *m <= 0.0).collect();
        let mut envelope = Self {
            axis,
            unit: axis.unit().into(),
            reach: side(above),
            reach_below: (below.len() > 1).then(|| side(below)),
            points,
            label: String::new(),
        };
        envelope.label = envelope.text();
        envelope
    }

    /// The envelope as the board prints it: `2 [1, 3] periods`, `-25 .. 50%`, `≥ 10 deg` or
    /// `≤ -50 .. ≥ 100%` (kept to the grid's end), or `none`.
    fn text(&self) -> String {
        let grid = self.axis.grid();
        let end = |r: &Reach, last: f64| {
            let show = |m: f64| format!("{m}");
            let beyond = if last < 0.0 { "≤" } else { "≥" };
            match (r.largest, r.low, r.high) {
                (None, _, _) => None,
                (Some(l), Some(lo), _) if l == last && lo == last => Some(format!("{beyond} {}", show(l))),
                (Some(l), lo, hi) if lo == Some(l) && hi == Some(l) => Some(show(l)),
                (Some(l), lo, hi) => {
                    // Smaller first, on either side of zero.
                    let (lo, hi) = (lo.map_or("-".into(), show), hi.map_or("-".into(), show));
                    let (a, b) = if last < 0.0 { (hi, lo) } else { (lo, hi) };
                    Some(format!("{} [{a}, {b}]", show(l)))
                }
            }
        };
        let unit = match self.axis.unit() {
            "%" => "%".to_string(),
            u => format!(" {u}"),
        };
        let up = end(&self.reach, grid[grid.len() - 1]);
        match (up, self.reach_below.as_ref().map(|r| end(r, grid[0]))) {
            (None, _) | (_, Some(None)) => "none".into(),
            (Some(up), Some(Some(down))) => format!("{down} .. {up}{unit}"),
            (Some(up), None) => format!("{up}{unit}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scores(axis: Axis, rates: &[usize]) -> AxisEnvelope {
        let points = axis
            .grid()
            .iter()
            .zip(rates)
            .map(|(m, k)| PointScore::new(*m, *k, 100))
            .collect();
        AxisEnvelope::of(axis, points)
    }

    #[test]
    fn the_reach_stops_at_the_first_point_below_ninety_percent_and_its_interval_at_the_wilson_bounds() {
        // 100, 100, 92, 85, 40: kept to 2 periods; 92/100 has a Wilson low of 0.85 (not sure)
        // and 85/100 a high of 0.91 (not ruled out); 40 rules out the rest.
        let e = scores(Axis::Latency, &[100, 100, 92, 85, 40]);
        assert_eq!(
            e.reach,
            Reach {
                largest: Some(2.0),
                low: Some(1.0),
                high: Some(3.0)
            }
        );
        assert_eq!(e.reach_below, None);
        assert_eq!(e.label, "2 [1, 3] periods");
        // A controller that fails at zero has no envelope, whatever the grid says further out.
        let none = scores(Axis::Focal, &[10, 100, 100, 100, 100, 100]);
        assert_eq!(none.reach.largest, None);
        assert_eq!(none.label, "none");
        // Kept on the whole grid.
        assert_eq!(scores(Axis::HandEye, &[100; 6]).label, "≥ 10 deg");
    }

    #[test]
    fn depth_reaches_both_ways_from_zero() {
        // Grid -50, -25, 0, 25, 50, 100.
        let e = scores(Axis::Depth, &[30, 100, 100, 100, 100, 50]);
        assert_eq!(e.reach.largest, Some(50.0));
        assert_eq!(e.reach_below.unwrap().largest, Some(-25.0));
        assert_eq!(e.label, "-25 .. 50%");
        assert_eq!(scores(Axis::Depth, &[100; 6]).label, "≤ -50 .. ≥ 100%");
        assert_eq!(
            scores(Axis::Depth, &[95, 100, 100, 100, 100, 100]).label,
            "-50 [-50, -25] .. ≥ 100%"
        );
        // A point not run ends the reach before it.
        let partial = AxisEnvelope::of(
            Axis::Latency,
            vec![PointScore::new(0.0, 100, 100), PointScore::new(2.0, 100, 100)],
        );
        assert_eq!(partial.reach.largest, Some(0.0));
    }
}
