//! The readable output: header, one table row per grid interval, the verdict as last line.

use super::query::{Header, Query};
use crate::common::{fmt_num, shown};
use query::joint_label as joint;
pub use query::{kind_name, verdict_line};
use std::fmt::Write;

/// A state component with 4 decimals; rounding residue such as 1e-19 (a solver's zero)
/// prints as 0.0000, never as -0.0000.
fn comp(v: f64) -> String {
    let s = format!("{v:.4}");
    if s.trim_start_matches('-').bytes().all(|b| b == b'0' || b == b'.') {
        "0.0000".into()
    } else {
        s
    }
}

/// A state as `(a, b, c | d, e, f)`: position | velocity.
fn state(s: &[f64; 6]) -> String {
    format!(
        "({}, {}, {} | {}, {}, {})",
        comp(s[0]),
        comp(s[1]),
        comp(s[2]),
        comp(s[3]),
        comp(s[4]),
        comp(s[5])
    )
}

/// A 3-vector as `(a, b, c)`.
fn vec3(v: &[f64; 3], prec: usize) -> String {
    format!(
        "({}, {}, {})",
        fmt_num(v[0], prec),
        fmt_num(v[1], prec),
        fmt_num(v[2], prec)
    )
}

/// The header lines.
pub fn header_text(h: &Header) -> String {
    let mut s = String::new();
    let e = &h.entry;
    let p = &e.problem;
    let q = &h.query;
    let d = &h.deformation;
    let g = &h.grid;
    let _ = writeln!(
        s,
        "robot {} ({}); tau_max {} N m; workspace q2 in [{:.4}, {:.4}] rad",
        shown(&h.robot.name),
        shown(&h.robot.file),
        vec3(&h.robot.tau_max, 3),
        h.robot.q2_range[0],
        h.robot.q2_range[1]
    );
    let _ = writeln!(
        s,
        "library {} ({} entries, {} solved)",
        shown(&h.library.file),
        h.library.entries,
        h.library.solved
    );
    let how = match e.selected_by {
        "nearest" => "nearest to the query",
        "flag" => "chosen by --entry",
        _ => "accepted by a fallback",
    };
    let _ = writeln!(
        s,
        "entry #{} `{}` ({how}; distance {} m, scaled metric d^2 = dx^2 + dy^2 + (L dphi)^2 + T^2 (dvx^2 + dvy^2 + (L domega)^2), \
         L = {} m/rad, T = {} s, over the end state{})",
        e.index,
        shown(&e.name),
        fmt_num(e.distance, 4),
        e.metric.angle_length,
        e.metric.time_constant,
        if q.start_given { " and the start state" } else { "" }
    );
    let _ = writeln!(
        s,
        "  problem: tf {} s, N = {}, cost {}{}, start {}, end {}",
        fmt_num(p.tf, 4),
        p.intervals,
        p.cost.name(),
        p.time_weight
            .map(|w| format!(", time weight {w}"))
            .unwrap_or_default(),
        state(&p.start),
        state(&p.end)
    );
    let _ = writeln!(
        s,
        "query: start {}{}, end {}, t_h {} s (time scale r = tf/t_h = {})",
        state(&q.start),
        if q.start_given { "" } else { " (the entry's)" },
        state(&q.end),
        fmt_num(q.motion_time, 4),
        fmt_num(d.time_scale, 4)
    );
    let _ = writeln!(
        s,
        "deformation: start delta {}, end delta {}, max |delta(t)| <= {} (m, m, rad)",
        state(&d.start_delta),
        state(&d.end_delta),
        vec3(&d.max_deviation, 4)
    );
    let _ = writeln!(
        s,
        "grid: {} intervals = {} optimal nodes ({} intervals) + K = {} deformation segments; split depth {} (tolerance {} tau_max), refinement budget {} evaluations",
        g.intervals,
        g.optimal_nodes,
        g.optimal_intervals,
        g.segments,
        q.split_depth,
        fmt_num(q.split_tolerance, 3),
        q.refine_budget
    );
    let _ = writeln!(
        s,
        "controller: kp {} 1/s^2, kv {} 1/s; d_bar {} N m; verdict by the {}",
        vec3(&q.gains.kp, 0),
        vec3(&q.gains.kv, 0),
        fmt_num(q.d_bar, 4),
        kind_name(q.bound)
    );
    s
}

/// The whole text output of a query: header, tracking bounds, the interval table, the per-joint
/// summary and the verdict line (the simulation table, when run, is printed before the verdict
/// by the caller passing it as `extra`).
pub fn render(q: &Query<'_>, extra: &str) -> String {
    let r = q.report();
    let h = &q.header;
    let mut s = header_text(h);
    let t = &r.tracking;
    let _ = writeln!(
        s,
        "tracking (sound, L1 impulse response): |e| <= {} rad, |edot| <= {} rad/s, |u| <= {} rad/s^2; \
         paper's (32): |e| <= {}, |edot| <= {}",
        vec3(&t.e, 3),
        vec3(&t.edot, 3),
        vec3(&t.u, 3),
        vec3(&t.e_paper, 3),
        vec3(&t.edot_paper, 3)
    );
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "{:>4} {:>8} {:>8} {:>10} {:>10} {:>10} {:>10} {:>11} {:>10} {:>10} {:>10} {:>13}",
        "#",
        "t0",
        "t1",
        "|qdot_d|",
        "|qddot_d|",
        "|e|",
        "|edot|",
        "tau_bound",
        "tau1,bound",
        "tau2,bound",
        "tau3,bound",
        "margin"
    );
    let _ = writeln!(
        s,
        "{:>4} {:>8} {:>8} {:>10} {:>10} {:>10} {:>10} {:>11} {:>10} {:>10} {:>10} {:>13}",
        "",
        "(s)",
        "(s)",
        "(rad/s)",
        "(rad/s^2)",
        "(rad)",
        "(rad/s)",
        "paper (N m)",
        "(N m)",
        "(N m)",
        "(N m)",
        "(min, joint)"
    );
    let inf = |v: &[f64; 3]| v.iter().fold(0.0f64, |m, x| m.max(*x));
    for (n, ir) in r.intervals.iter().enumerate() {
        let (j, rel) = (0..3).fold((0, f64::INFINITY), |(b, m), i| {
            if ir.relative_margin[i] < m || ir.relative_margin[i].is_nan() {
                (i, ir.relative_margin[i])
            } else {
                (b, m)
            }
        });
        let margin = if rel.is_finite() {
            format!("{:.1} % j{}", 100.0 * rel, j + 1)
        } else {
            format!("unbounded j{}", j + 1)
        };
        let tau = |v: f64| {
            if v.is_finite() {
                fmt_num(v, 4)
            } else {
                "inf".into()
            }
        };
        let _ = writeln!(
            s,
            "{:>4} {:>8.4} {:>8.4} {:>10} {:>10} {:>10} {:>10} {:>11} {:>10} {:>10} {:>10} {:>13}{}",
            n,
            ir.t0,
            ir.t1,
            fmt_num(inf(&ir.qd_local), 3),
            fmt_num(inf(&ir.qdd_local), 3),
            format!("{:.2e}", inf(&ir.e)),
            format!("{:.2e}", inf(&ir.edot)),
            format!("{:.3e}", ir.tau_paper),
            tau(ir.tau_sound[0]),
            tau(ir.tau_sound[1]),
            tau(ir.tau_sound[2]),
            margin,
            if ir.kinematic_ok {
                ""
            } else {
                "  q2 not proven in the workspace"
            }
        );
    }
    let _ = writeln!(
        s,
        "{:>4} {:>8} {:>8} {:>10} {:>10} {:>10} {:>10} {:>11} {:>10} {:>10} {:>10}",
        "",
        "",
        "",
        "",
        "",
        "",
        "",
        "tau_max",
        fmt_num(h.robot.tau_max[0], 4),
        fmt_num(h.robot.tau_max[1], 4),
        fmt_num(h.robot.tau_max[2], 4)
    );
    let _ = writeln!(s);
    let paper_joint = r.intervals.iter().fold([0.0f64; 3], |m, i| {
        std::array::from_fn(|k| m[k].max(i.tau_paper_joint[k]))
    });
    let _ = writeln!(
        s,
        "largest bounds over the motion: sound {} N m; paper scalar (34) {:.3e} N m ({}); \
         paper-style per joint ({:.3e}, {:.3e}, {:.3e}) N m",
        vec3(&r.sound.max_bound, 4),
        r.paper.max_bound[0],
        if r.paper.feasible {
            "within every limit"
        } else {
            "above the smallest limit: the paper's bound alone would reject this motion"
        },
        paper_joint[0],
        paper_joint[1],
        paper_joint[2]
    );
    s.push_str(extra);
    let _ = writeln!(s, "{}", verdict_line(r, h));
    s
}

/// `--summary`: the header line (robot, library, entry), the verdict line, then per joint
/// its smallest relative torque margin under the deciding bound (the sound per-joint bound,
/// or the paper's scalar (34) against each joint's tau_max) and the interval where it binds.
pub fn summary(q: &Query<'_>) -> String {
    let (r, h) = (q.report(), &q.header);
    let e = &h.entry;
    let mut s = format!(
        "robot: {} ({}), library: {}, entry: {} (#{}, {}, distance {} m)\n",
        shown(&h.robot.name),
        shown(&h.robot.file),
        shown(&h.library.file),
        shown(&e.name),
        e.index,
        e.selected_by,
        fmt_num(e.distance, 4)
    );
    let _ = writeln!(s, "{}", verdict_line(r, h));
    for j in 0..3 {
        let tau_max = h.robot.tau_max[j];
        let bound = |ir: &deform::IntervalReport| match r.decided_by {
            deform::BoundKind::Sound => ir.tau_sound[j],
            deform::BoundKind::Paper => ir.tau_paper,
        };
        // the first interval of the largest bound; a NaN bound binds (it proves nothing)
        let mut worst: Option<(usize, f64)> = None;
        for (k, ir) in r.intervals.iter().enumerate() {
            let b = bound(ir);
            if worst.is_none_or(|(_, wb)| !wb.is_nan() && (b > wb || b.is_nan())) {
                worst = Some((k, b));
            }
        }
        let line = match worst {
            Some((k, b)) => {
                let ir = &r.intervals[k];
                format!(
                    "{}  margin {:>6.1} %  (bound {} of {} N m on [{:.3}, {:.3}] s)",
                    joint(j),
                    100.0 * (tau_max - b) / tau_max,
                    fmt_num(b, 3),
                    fmt_num(tau_max, 3),
                    ir.t0,
                    ir.t1
                )
            }
            None => format!("{}  margin -  (no interval)", joint(j)),
        };
        let _ = writeln!(s, "{line}");
    }
    s
}

/// The fallback lines of the text output: each step as it ran, then the outcome. A step's
/// best attempt is a full check's margin, or (a failed early-exit check) the first failure
/// it found, which is not the smallest margin.
pub fn fallback_lines(f: &deform::FallbackOutcome) -> String {
    let mut s = String::from("\nfallbacks (the base check failed):\n");
    for st in &f.steps {
        let best = st.best.as_ref().map_or("nothing to try".to_string(), |b| {
            let what = match (&b.first_failure, b.full_check) {
                (Some(ff), false) => attempt_failure(ff),
                _ => format!("best margin {:+.2} %", 100.0 * b.relative_margin),
            };
            format!(
                "{what} (entry {}, K = {}, kp = [{:.0}, {:.0}, {:.0}], t_h = {:.4} s)",
                b.entry, b.segments, b.gains.kp[0], b.gains.kp[1], b.gains.kp[2], b.motion_time
            )
        });
        let _ = writeln!(
            s,
            "  {:<17} {:?}: {} checks, {best}",
            st.step.to_string(),
            st.status,
            st.checks
        );
        for n in &st.notes {
            let _ = writeln!(s, "    note: {}", shown(n));
        }
    }
    let _ = writeln!(s, "fallback: {}", shown(&f.summary()));
    s
}

/// Where an early-exit check stopped, e.g. `fails: interval 12, joint 3, bound 1.62 > 1.50
/// N m (first failure found; not a full check)`.
fn attempt_failure(f: &deform::FirstFailure) -> String {
    let what = match f.joint {
        Some(j) => format!(
            "{}, bound {} > {} N m",
            joint(j),
            fmt_num(f.bound, 4),
            fmt_num(f.tau_max, 4)
        ),
        None => "q2 not proven in the workspace".to_string(),
    };
    format!(
        "fails: interval {} [{:.4}, {:.4}] s, {what} (first failure found; not a full check)",
        f.interval, f.t0, f.t1
    )
}
