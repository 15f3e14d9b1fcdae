//! `deform`: the online stage. Deforms the library entry nearest to a goal and prints the
//! feasibility check of the deform crate as a table or JSON, optionally with a closed-loop
//! simulation ([`simulate`]), a plot ([`plot`]) and the joint trajectory for a controller
//! ([`emit`]).
//!
//! The flow: [`args`] (raw flags) -> [`config`] (typed, validated before any work) ->
//! [`query`] (robot, library, entry, check) -> outputs ([`text`], [`json`]) and the exit code
//! (0 feasible, 3 infeasible, 2 bad input, 1 internal error or a simulated violation).

// `!(a <= b)` is deliberate: it is true for NaN, so a NaN never passes a check.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod args;
pub mod budget;
pub mod config;
pub mod emit;
pub mod emit_joint;
pub mod joint;
pub mod json;
pub mod plot;
pub mod plot_joint;
pub mod query;
pub mod simulate;
pub mod text;

use crate::common::{CliError, EXIT_INFEASIBLE, EXIT_INTERNAL, EXIT_OK, print_err, print_out, shown};
use args::DeformArgs;
use config::DeformConfig;
use deform::JointSampler;

/// The hint on stderr appears only when the refinement's budget, not the motion, decided and
/// the enclosure exceeds its limit by at most this fraction of tau_max: then a larger budget
/// may plausibly prove the motion (refinement shrinks an enclosure towards the true range,
/// linearly in the sub-interval's length); a motion whose bound is far above is left alone.
const HINT_DEFICIT: f64 = 0.10;

/// The factor by which the hint multiplies the budget.
const HINT_BUDGET_FACTOR: u32 = 8;

/// Runs `deform` and returns its exit code.
pub fn run(args: &DeformArgs) -> Result<i32, CliError> {
    let cfg = DeformConfig::from_args(args)?;
    let budget = budget::Budget::start(cfg.max_time, budget::LESS_WORK);
    // The session selects, deforms and checks, and when the check fails runs the paper's
    // remedies (then retiming when allowed) and re-checks the accepted parameters, so every
    // output below shows the motion that may be started.
    let (session, robot_source) = query::open_session(&cfg)?;
    if let (Some(e), None) = (&cfg.emit, cfg.motion_time) {
        // the size limit of --emit before the check, at the longest motion the query may pick
        let longest = session
            .library()
            .outlines()
            .filter(|o| o.is_solved())
            .fold(0.0f64, |m, o| m.max(o.problem.tf));
        emit::SampleTimes::new(longest, e.rate)?;
    }
    let q = query::run_query(&cfg, &session, &robot_source)?;
    let fallback = q.answer.fallback.as_ref();
    let deformed = &q.answer.deformed;

    let simulation = if cfg.simulate && q.report().kinematic_ok {
        budget.enter("simulating the motion (--simulate)");
        Some(simulate::run(&q, deformed)?)
    } else {
        None
    };
    budget.disarm();
    let sim_skipped = (cfg.simulate && simulation.is_none()).then(|| {
        "the motion is not proven inside the workspace, so it may have no joint trajectory".to_string()
    });

    if let Some(p) = &cfg.plot {
        plot::draw(p, &q, simulation.as_ref())?;
    }

    let feasible = q.report().feasible;
    let mut notes: Vec<String> = Vec::new();
    let emitted = match &cfg.emit {
        Some(e) if feasible || e.force => {
            let sampler = JointSampler::new(q.arm(), deformed);
            let meta = emit::meta(&q, &cfg.settings.gains, e.rate, !feasible)?;
            let out = emit::write(q.arm(), &sampler, e, &meta, !feasible)?;
            if !feasible {
                notes.push(format!(
                    "deform: warning: wrote {} although the motion is infeasible (--force)",
                    shown(&e.path.display().to_string())
                ));
            }
            Some(out)
        }
        Some(e) => {
            notes.push(format!(
                "deform: not writing {}: the motion is infeasible; pass --force to write it anyway",
                shown(&e.path.display().to_string())
            ));
            None
        }
        None => None,
    };

    // When the budget, not the motion, decided and the bound is close to its limit, a larger
    // budget is the user's to afford: say so (on stderr, the verdict stays last on stdout).
    let rf = &q.report().refinement;
    let deficit = -q.report().deciding_margin();
    if !feasible && q.report().undecided() && rf.budget_spent && deficit <= HINT_DEFICIT {
        let more = rf
            .budget
            .saturating_mul(HINT_BUDGET_FACTOR)
            .clamp(1, deform::MAX_REFINE_BUDGET);
        notes.push(format!(
            "deform: hint: undecided within budget: the sound bound exceeds tau_max by {:.1} % of it and no point \
             value does; --refine-budget {more} (interval evaluations) refines further and may prove this motion \
             feasible",
            100.0 * deficit
        ));
    }
    let violations = simulation.as_ref().map_or(0, |s| s.violations.len());
    let code = if violations > 0 {
        EXIT_INTERNAL
    } else if feasible {
        EXIT_OK
    } else {
        EXIT_INFEASIBLE
    };

    // a verdict that cannot be printed must not pass for a printed one: the exit code says so
    let lost = match code {
        EXIT_OK => "the report (verdict: feasible)",
        EXIT_INFEASIBLE => "the report (verdict: infeasible)",
        _ => "the report",
    }
    .to_string();
    if cfg.json {
        let doc = json::document(
            &q,
            simulation.as_ref(),
            sim_skipped.as_deref(),
            emitted.as_ref(),
            fallback,
            &cfg,
            code,
        )?;
        print_out(&format!("{doc}\n"), &lost)?;
    } else if cfg.summary {
        print_out(&text::summary(&q), &lost)?;
    } else {
        let mut extra = String::new();
        if let Some(s) = &simulation {
            extra.push_str(&simulate::render(s, &q));
        }
        if let Some(why) = &sim_skipped {
            extra.push_str(&format!("\nsimulation skipped: {why}\n"));
        }
        if let Some(e) = &emitted {
            extra.push_str(&format!(
                "emitted {} rows at {} Hz to {} ({})\n",
                e.rows,
                e.rate,
                shown(&e.file),
                e.format
            ));
        }
        if let Some(p) = &cfg.plot {
            extra.push_str(&format!("plot written to {}\n", shown(&p.display().to_string())));
        }
        if let Some(f) = fallback {
            extra.push_str(&text::fallback_lines(f));
        }
        print_out(&text::render(&q, &extra), &lost)?;
    }
    for n in &notes {
        print_err(n, "a note of the report")?;
    }
    if violations > 0 {
        return Err(CliError::internal(format!(
            "--simulate: {violations} simulated torque(s) exceed their sound bound (printed as VIOLATION): \
             the bound is wrong; this is a bug, please report the query"
        )));
    }
    Ok(code)
}
