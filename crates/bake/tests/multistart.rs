//! The multi-start's rule on a small NLP with two local minima, and the entry-level refusal of
//! a saddle point (issue 18).

use sqp::{EvalError, Nlp, SecondOrderVerdict, SolveStatus, SqpSettings, solve};

/// `min (x^2 - 1)^2 + a x + y^2 + b z^2  s.t.  y + c z = 0`: with `a = 0.3` two local minima in x,
/// near x = -1.04 (the lower, J ~ -0.30) and x = +0.96 (J ~ +0.29); `b < 0` with `c = 0` makes
/// the point x* with z = 0 a saddle along z (which the SQP cannot leave from z = 0: the
/// gradient in z vanishes there).
struct Wells {
    a: f64,
    b: f64,
    c: f64,
}

impl Nlp for Wells {
    fn n_vars(&self) -> usize {
        3
    }
    fn n_eq(&self) -> usize {
        1
    }
    fn n_ineq(&self) -> usize {
        0
    }
    fn bounds(&self, lb: &mut [f64], ub: &mut [f64]) {
        lb.fill(f64::NEG_INFINITY);
        ub.fill(f64::INFINITY);
    }
    fn objective(&self, v: &[f64]) -> Result<f64, EvalError> {
        let (x, y, z) = (v[0], v[1], v[2]);
        Ok((x * x - 1.0).powi(2) + self.a * x + y * y + self.b * z * z)
    }
    fn gradient(&self, v: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        let (x, y, z) = (v[0], v[1], v[2]);
        g[0] = 4.0 * x * (x * x - 1.0) + self.a;
        g[1] = 2.0 * y;
        g[2] = 2.0 * self.b * z;
        Ok(())
    }
    fn constraints(&self, v: &[f64], c: &mut [f64]) -> Result<(), EvalError> {
        c[0] = v[1] + self.c * v[2];
        Ok(())
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        vec![(0, 1), (0, 2)]
    }
    fn jacobian_values(&self, _: &[f64], vals: &mut [f64]) -> Result<(), EvalError> {
        vals[0] = 1.0;
        vals[1] = self.c;
        Ok(())
    }
    fn hessian_structure(&self) -> Vec<(usize, usize)> {
        vec![(0, 0), (1, 1), (2, 2)]
    }
    fn hessian_values(&self, v: &[f64], sigma: f64, _: &[f64], vals: &mut [f64]) -> Result<(), EvalError> {
        let x = v[0];
        vals[0] = sigma * (12.0 * x * x - 4.0);
        vals[1] = sigma * 2.0;
        vals[2] = sigma * 2.0 * self.b;
        Ok(())
    }
}

fn record(sol: &sqp::SqpSolution) -> library::SolveRecord {
    library::SolveRecord {
        status: bake::solve::status_words(&sol.stats.status, 100),
        sqp_iterations: sol.stats.iterations as u32,
        qp_iterations: sol.stats.qp_iterations as u32,
        objective: sol.stats.objective,
        max_defect: sol.stats.constraint_violation,
        kkt_residual: sol.stats.kkt_residual,
    }
}

#[test]
fn the_multistart_keeps_the_lower_of_two_local_minima() {
    let nlp = Wells {
        a: 0.3,
        b: 1.0,
        c: 1.0,
    };
    // the starts in their fixed order: the first leads to the worse minimum
    let starts = [[1.5, 0.2, 0.1], [-1.5, 0.2, 0.1]];
    let sols: Vec<sqp::SqpSolution> = starts
        .iter()
        .map(|x0| solve(&nlp, x0, SqpSettings::default()).expect("solves"))
        .collect();
    let mut objectives = Vec::new();
    for s in &sols {
        assert_eq!(s.stats.status, SolveStatus::Converged);
        assert!(s.is_local_minimum(), "{:?}", s.stats.second_order);
        let r = record(s);
        objectives.push(
            bake::solve_failure(&s.stats.status, &r, s.stats.second_order.as_ref())
                .is_none()
                .then_some(r.objective),
        );
    }
    assert!(
        sols[0].x[0] > 0.9 && sols[1].x[0] < -1.0,
        "{:?} {:?}",
        sols[0].x,
        sols[1].x
    );
    assert!(objectives[1].unwrap() < objectives[0].unwrap() - 0.5);
    assert_eq!(
        bake::lowest_objective(&objectives),
        Some(1),
        "the better minimum wins"
    );
    // the tie rule: within TIE_REL the earlier start stays; a failed start is never picked
    let j = objectives[1].unwrap();
    assert_eq!(
        bake::lowest_objective(&[Some(j), Some(j * (1.0 + 0.1 * bake::TIE_REL))]),
        Some(0)
    );
    assert_eq!(bake::lowest_objective(&[Some(j), Some(j - 1e-3)]), Some(1));
    assert_eq!(bake::lowest_objective(&[None, Some(2.0), None]), Some(1));
    assert_eq!(bake::lowest_objective(&[None, Some(f64::NAN)]), None);
}

#[test]
fn a_saddle_point_is_refused_as_an_entry() {
    // z = 0 with negative curvature along z, which the constraint y = 0 leaves free (c = 0)
    let nlp = Wells {
        a: 0.3,
        b: -1.0,
        c: 0.0,
    };
    let sol = solve(&nlp, &[-1.5, 0.2, 0.0], SqpSettings::default()).expect("solves");
    assert_eq!(sol.stats.status, SolveStatus::Converged, "a KKT point");
    let check = sol.stats.second_order.expect("a converged solve is checked");
    assert_eq!(check.verdict, SecondOrderVerdict::Saddle);
    let r = record(&sol);
    // the first-order figures alone would pass it
    assert_eq!(bake::solve::failure_reason(&sol.stats.status, &r), None);
    let reason = bake::solve_failure(&sol.stats.status, &r, Some(&check)).expect("refused");
    assert!(reason.starts_with("converged to a saddle point"), "{reason}");
    assert_eq!(
        bake::solve::second_order_of(Some(&check)),
        library::SecondOrder::Saddle
    );
    // so the multi-start never keeps it, however low its objective
    assert_eq!(bake::lowest_objective(&[Some(5.0), None]), Some(0));
    // the same point with z's curvature positive is a local minimum
    let ok = Wells {
        a: 0.3,
        b: 1.0,
        c: 0.0,
    };
    let sol = solve(&ok, &[-1.5, 0.2, 0.0], SqpSettings::default()).expect("solves");
    assert!(sol.is_local_minimum());
    assert_eq!(
        bake::solve_failure(&sol.stats.status, &record(&sol), sol.stats.second_order.as_ref()),
        None
    );
}
