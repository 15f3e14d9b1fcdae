//! The verdict in one line, as the text report ends and the JSON document carries it.

use crate::fmt_num;
use crate::header::Header;
use deform::{BoundKind, Report, Verdict};

/// The name of joint `i` (0-based) as text and JSON name it: [`crate::PLANAR3_JOINT_NAMES`],
/// 1-based as in the paper.
pub fn joint_label(i: usize) -> String {
    crate::PLANAR3_JOINT_NAMES
        .get(i)
        .map_or_else(|| format!("joint {}", i + 1), |n| n.to_string())
}

/// Name of a bound kind in prose.
pub fn kind_name(k: BoundKind) -> &'static str {
    match k {
        BoundKind::Sound => "sound per-joint bound",
        BoundKind::Paper => "paper scalar bound (34)",
    }
}

/// The verdict in one line: feasible or not, why, the binding joint and interval, the margin.
pub fn verdict_line(report: &Report, header: &Header) -> String {
    let kind = kind_name(report.decided_by);
    let decide = match report.decided_by {
        BoundKind::Sound => &report.sound,
        BoundKind::Paper => &report.paper,
    };
    let binding = decide.binding.map(|b| {
        format!(
            "{} on interval {} [{:.4}, {:.4}] s: bound {} N m of tau_max {} N m, margin {} N m ({:.1} %)",
            joint_label(b.joint),
            b.interval,
            b.t0,
            b.t1,
            fmt_num(b.bound, 4),
            fmt_num(b.tau_max, 4),
            fmt_num(b.margin, 4),
            100.0 * b.relative_margin
        )
    });
    let binding = binding.unwrap_or_else(|| "no binding interval".into());
    match report.verdict {
        Verdict::Feasible => format!("verdict: FEASIBLE ({kind}); binding {binding}"),
        Verdict::TorqueLimit { .. } => match report.refinement.in_fact {
            Some(p) => format!(
                "verdict: INFEASIBLE in fact: the undisturbed torque of {} reaches {} N m at t = {:.4} s \
                 (interval {}), above tau_max {} N m; {kind}: {binding}",
                joint_label(p.joint),
                fmt_num(p.torque, 4),
                p.t,
                p.interval,
                fmt_num(p.tau_max, 4)
            ),
            None if report.undecided() => {
                let rf = &report.refinement;
                let why = if rf.budget_spent {
                    format!(
                        "the refinement budget of {} interval evaluations was spent",
                        rf.budget
                    )
                } else if rf.error_limited {
                    "the tracking-error share of the bound exceeds the limit, which bisection in time cannot close"
                        .to_string()
                } else if rf.depth_reached {
                    "the refinement reached its depth".to_string()
                } else {
                    "refinement is off (--refine-budget 0)".to_string()
                };
                format!(
                    "verdict: INFEASIBLE (undecided within budget, {kind}): {why}; no point value above a limit was \
                     found, the enclosure still exceeds it: {binding}"
                )
            }
            None => format!("verdict: INFEASIBLE ({kind}): torque limit exceeded by {binding}"),
        },
        Verdict::Workspace { interval, certain } => {
            let ir = &report.intervals[interval.min(report.intervals.len() - 1)];
            let q2 = header.robot.q2_range;
            format!(
                "verdict: INFEASIBLE: q2 {} the workspace [{:.4}, {:.4}] rad on interval {interval} [{:.4}, {:.4}] s{}",
                if certain { "leaves" } else { "is not proven inside" },
                q2[0],
                q2[1],
                ir.t0,
                ir.t1,
                if certain {
                    " (a point of the motion is outside)"
                } else {
                    " (unproven at the bisection depth)"
                }
            )
        }
    }
}
