//! `ocp-bake robot`: prints the loaded robot and, for a configuration or a pose, its
//! kinematics and dynamics, all computed from the model. A planar3 file (docs/method.md §1 as TOML)
//! goes through the closed form; a URDF overlay (a robot file with a `urdf` key, e.g.
//! `robots/panda.toml`) through [`robot::chain`].

use crate::common::{CliError, EXIT_OK, fmt_num, load_robot, parse_numbers, print_out, shown};
use crate::outln;
use clap::Args;
use nalgebra::{DMatrix, Matrix3};
use robot::chain::{self, Chain, Data};
use serde_json::json;
use std::path::PathBuf;

/// The version of `ocp-bake robot --json`'s layout (bumped when a field changes meaning or goes).
pub const ROBOT_SCHEMA_VERSION: u32 = 1;

/// Flags of `ocp-bake robot`.
#[derive(Debug, Args)]
pub struct RobotArgs {
    /// Robot file: docs/method.md §1 as TOML (planar3), or a URDF overlay such as robots/panda.toml.
    #[arg(long, default_value = "configs/planar3.toml", value_name = "FILE")]
    pub robot: PathBuf,
    /// Joint positions q1,q2,... (rad or m; one per joint): prints forward kinematics and
    /// the matrices at q.
    #[arg(
        long,
        value_name = "Q1,Q2,...",
        allow_hyphen_values = true,
        conflicts_with = "x"
    )]
    pub q: Option<String>,
    /// Task pose x,y,phi (m, m, rad): prints inverse kinematics (elbow branch) and the matrices there.
    #[arg(long, value_name = "X,Y,PHI", allow_hyphen_values = true)]
    pub x: Option<String>,
    /// Print one JSON document instead of tables.
    #[arg(long)]
    pub json: bool,
}

fn m3(a: &[[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| a[i][j])
}

fn row(v: &[f64; 3]) -> String {
    v.iter()
        .map(|x| format!("{:>12}", fmt_num(*x, 6)))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Runs `ocp-bake robot`.
pub fn run(args: &RobotArgs) -> Result<i32, CliError> {
    if robot::chain::is_chain_file(&args.robot) {
        return run_chain(args);
    }
    let arm = load_robot(&args.robot)?;
    let q = match (&args.q, &args.x) {
        (Some(q), _) => Some(parse_numbers::<3>("--q", q)?),
        (None, Some(x)) => {
            let x = parse_numbers::<3>("--x", x)?;
            Some(arm.inverse_kinematics(&x).map_err(|e| {
                CliError::input(format!(
                    "--x {},{},{}: {e}; pick a pose inside the workspace",
                    x[0], x[1], x[2]
                ))
            })?)
        }
        (None, None) => None,
    };
    let state = q.map(|q| {
        let x = arm.forward_kinematics(&q);
        let j = arm.jacobian(&q);
        let sv = m3(&j).singular_values();
        let m = arm.mass_matrix(&q);
        let g = arm.gravity_torque(&q);
        (q, x, j, sv.min(), sv.max(), m, g)
    });
    if args.json {
        let mut doc = json!({
            "schema_version": ROBOT_SCHEMA_VERSION,
            "kind": "planar3",
            "robot": arm.name,
            "length": arm.length, "mass": arm.mass, "com": arm.com, "inertia": arm.inertia,
            "viscous": arm.viscous, "coulomb": arm.coulomb, "armature": arm.armature,
            "tau_max": arm.tau_max, "gravity": arm.gravity, "friction_smoothing": arm.friction_smoothing,
            "workspace": {"q2_min": arm.q2_min, "q2_max": arm.q2_max},
        });
        if let Some((q, x, j, smin, smax, m, g)) = &state {
            doc["q"] = json!(q);
            doc["x"] = json!(x);
            doc["jacobian"] = json!(j);
            doc["sigma_min"] = json!(smin);
            doc["sigma_max"] = json!(smax);
            doc["mass_matrix"] = json!(m);
            doc["gravity_torque"] = json!(g);
        }
        let mut text = serde_json::to_string_pretty(&doc).map_err(|e| CliError::internal(e.to_string()))?;
        text.push('\n');
        print_out(&text, "the robot's description")?;
        return Ok(EXIT_OK);
    }
    let mut out = String::new();
    outln!(
        out,
        "robot {} ({})",
        shown(&arm.name),
        shown(&args.robot.display().to_string())
    );
    outln!(
        out,
        "{:<22}{:>12} {:>12} {:>12}",
        "",
        "link 1",
        "link 2",
        "link 3"
    );
    let params: [(&str, [f64; 3]); 8] = [
        ("length (m)", arm.length),
        ("mass (kg)", arm.mass),
        ("com (m)", arm.com),
        ("inertia (kg m^2)", arm.inertia),
        ("viscous (N m s)", arm.viscous),
        ("coulomb (N m)", arm.coulomb),
        ("armature (kg m^2)", arm.armature),
        ("tau_max (N m)", arm.tau_max),
    ];
    for (name, v) in params {
        outln!(out, "{name:<22}{}", row(&v));
    }
    outln!(
        out,
        "gravity {} m/s^2 along -y; Coulomb smoothing {} rad/s; workspace q2 in [{}, {}] rad",
        arm.gravity,
        arm.friction_smoothing,
        arm.q2_min,
        arm.q2_max
    );
    if let Some((q, x, j, smin, smax, m, g)) = state {
        outln!(out);
        outln!(out, "{:<22}{}", "q (rad)", row(&q));
        outln!(out, "{:<22}{}", "x, y, phi", row(&x));
        outln!(out, "J (task Jacobian)");
        for r in &j {
            outln!(out, "{:<22}{}", "", row(r));
        }
        outln!(
            out,
            "sigma_min(J) = {}, sigma_max(J) = {}",
            fmt_num(smin, 6),
            fmt_num(smax, 6)
        );
        outln!(out, "M(q) (kg m^2)");
        for r in &m {
            outln!(out, "{:<22}{}", "", row(r));
        }
        outln!(out, "{:<22}{}", "G(q) (N m)", row(&g));
    }
    print_out(&out, "the robot's description")?;
    Ok(EXIT_OK)
}

/// Parses `n` comma-separated finite numbers (the chain's joint count is known only at run time).
fn parse_list(flag: &str, text: &str, n: usize) -> Result<Vec<f64>, CliError> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != n {
        return Err(CliError::input(format!(
            "{flag} takes {n} comma-separated numbers (one per joint), got {} in `{text}`",
            parts.len()
        )));
    }
    parts
        .iter()
        .enumerate()
        .map(|(i, p)| match p.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(CliError::input(format!(
                "{flag}: `{p}` (number {}) is not a finite number",
                i + 1
            ))),
        })
        .collect()
}

fn row_n(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{:>12}", fmt_num(*x, 6)))
        .collect::<Vec<_>>()
        .join(" ")
}

/// A limit for a table: `-` when there is none.
fn limit(v: f64) -> String {
    if v.is_finite() { fmt_num(v, 4) } else { "-".into() }
}

/// A limit for JSON: `null` when there is none.
fn limit_json(v: f64) -> serde_json::Value {
    if v.is_finite() {
        json!(v)
    } else {
        serde_json::Value::Null
    }
}

/// `ocp-bake robot` on a URDF chain: the joints with their limits and motor data, and at
/// `--q` the tip pose, the tip Jacobian J (base frame, rows vx vy vz wx wy wz), its extreme
/// singular values, M(q) and G(q).
fn run_chain(args: &RobotArgs) -> Result<i32, CliError> {
    let file = Chain::from_file(&args.robot).map_err(|e| CliError::input(e.to_string()))?;
    let m = &file.model;
    let n = m.nq();
    if args.x.is_some() {
        return Err(CliError::input(format!(
            "--x: {} is a URDF chain, which has no closed-form inverse kinematics; give --q with {n} joint positions",
            args.robot.display()
        )));
    }
    let q = args.q.as_deref().map(|t| parse_list("--q", t, n)).transpose()?;
    if let Some(q) = &q {
        for (v, j) in q.iter().zip(&m.joints) {
            if !(*v >= j.q_min && *v <= j.q_max) {
                return Err(CliError::input(format!(
                    "--q: {} = {v} is outside its limits [{}, {}]; give a configuration within the limits",
                    j.name, j.q_min, j.q_max
                )));
            }
        }
    }
    let state = q.map(|q| {
        let mut d = Data::<f64>::new(m);
        chain::jacobian(m, &mut d, &q);
        let jac = DMatrix::from_fn(6, n, |r, c| d.j[c][r]);
        let sv = jac.singular_values();
        let (tip, jrows) = (
            d.tip_pose,
            (0..6)
                .map(|r| jac.row(r).iter().copied().collect::<Vec<_>>())
                .collect::<Vec<_>>(),
        );
        chain::crba(m, &mut d, &q);
        let mm: Vec<Vec<f64>> = d.m.chunks(n).map(<[f64]>::to_vec).collect();
        chain::gravity(m, &mut d, &q);
        (q, tip, jrows, sv.min(), sv.max(), mm, d.tau.clone())
    });
    if args.json {
        let joints: Vec<_> = m
            .joints
            .iter()
            .map(|j| {
                json!({
                    "name": j.name, "type": j.kind.name(), "axis": j.axis,
                    "q_min": limit_json(j.q_min), "q_max": limit_json(j.q_max),
                    "v_max": limit_json(j.v_max), "tau_max": limit_json(j.tau_max),
                    "armature": j.armature, "viscous": j.viscous, "coulomb": j.coulomb,
                    "friction_smoothing": j.friction_smoothing,
                })
            })
            .collect();
        let mut doc = json!({
            "schema_version": ROBOT_SCHEMA_VERSION,
            "kind": "chain",
            "robot": m.name,
            "urdf": file.urdf_path.display().to_string(),
            "base": m.base_link, "tip": m.tip_link,
            "gravity": m.gravity,
            "joints": joints,
            "gains": {"kp": file.gains.kp, "kv": file.gains.kv},
        });
        if let Some((q, tip, j, smin, smax, mm, g)) = &state {
            doc["q"] = json!(q);
            doc["tip_translation"] = json!(tip.translation);
            doc["tip_rotation"] = json!(tip.rotation);
            doc["jacobian"] = json!(j);
            doc["sigma_min"] = json!(smin);
            doc["sigma_max"] = json!(smax);
            doc["mass_matrix"] = json!(mm);
            doc["gravity_torque"] = json!(g);
        }
        let mut text = serde_json::to_string_pretty(&doc).map_err(|e| CliError::internal(e.to_string()))?;
        text.push('\n');
        print_out(&text, "the robot's description")?;
        return Ok(EXIT_OK);
    }
    let mut out = String::new();
    outln!(
        out,
        "robot {} ({}; URDF {}): {n} joints from {} to {}",
        shown(&m.name),
        shown(&args.robot.display().to_string()),
        shown(&file.urdf_path.display().to_string()),
        shown(&m.base_link),
        shown(&m.tip_link)
    );
    outln!(
        out,
        "{:<22}{:<11}{:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}",
        "joint",
        "type",
        "q_min",
        "q_max",
        "v_max",
        "tau_max",
        "armature",
        "viscous",
        "coulomb",
        "v_s"
    );
    for j in &m.joints {
        outln!(
            out,
            "{:<22}{:<11}{:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}",
            shown(&j.name),
            j.kind.name(),
            limit(j.q_min),
            limit(j.q_max),
            limit(j.v_max),
            limit(j.tau_max),
            fmt_num(j.armature, 4),
            fmt_num(j.viscous, 4),
            fmt_num(j.coulomb, 4),
            fmt_num(j.friction_smoothing, 4)
        );
    }
    outln!(
        out,
        "units: rad, rad/s, N m (m, m/s, N for a prismatic joint), armature kg m^2; '-' is no limit; friction b qdot + k_c tanh(qdot / v_s)"
    );
    let g = m.gravity;
    outln!(
        out,
        "gravity ({}, {}, {}) m/s^2 in the base frame",
        g[0],
        g[1],
        g[2]
    );
    outln!(out, "gains kp {}", row_n(&file.gains.kp).trim_start());
    outln!(out, "gains kv {}", row_n(&file.gains.kv).trim_start());
    if let Some((q, tip, j, smin, smax, mm, gt)) = state {
        outln!(out);
        outln!(out, "{:<22}{}", "q", row_n(&q));
        outln!(out, "{:<22}{}", "tip position (m)", row_n(&tip.translation));
        outln!(out, "tip rotation (base frame)");
        for r in &tip.rotation {
            outln!(out, "{:<22}{}", "", row_n(r));
        }
        outln!(out, "J (tip, base frame; rows vx vy vz wx wy wz)");
        for (r, label) in j.iter().zip(["vx", "vy", "vz", "wx", "wy", "wz"]) {
            outln!(out, "{label:<22}{}", row_n(r));
        }
        outln!(
            out,
            "sigma_min(J) = {}, sigma_max(J) = {}",
            fmt_num(smin, 6),
            fmt_num(smax, 6)
        );
        outln!(out, "M(q)");
        for r in &mm {
            outln!(out, "{:<22}{}", "", row_n(r));
        }
        outln!(out, "{:<22}{}", "G(q)", row_n(&gt));
    }
    print_out(&out, "the robot's description")?;
    Ok(EXIT_OK)
}
