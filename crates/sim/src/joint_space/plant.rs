//! The robot behind the n-joint simulator: one trait ([`Plant`]) with the chain's
//! algorithms ([`ChainPlant`]) and planar3's closed form ([`Planar3Plant`]) behind it, so one
//! integrator, one disturbance set and one comparison serve every arm.

use robot::chain::{self, Data, Model};
use robot::{Mat3, Planar3, Vec3, mat_vec, solve3};

/// The dynamics the simulator and the disturbance models need, on the measured state, with
/// n = [`Plant::dof`] joints. All vectors are slices of n, matrices row-major n x n; a plant
/// holds its own workspace (`&mut self`), so nothing allocates per call.
pub trait Plant {
    /// Number of joints n.
    fn dof(&self) -> usize;

    /// The computed-torque command (docs/method.md §2) at the measured state (q, qdot) for
    /// the commanded acceleration `a` = qddot_d + kv edot + kp e:
    /// tau = M(q) a + C(q, qdot) qdot + G(q) + F(qdot), i.e. the inverse dynamics at
    /// qddot = a.
    fn commanded_torque(&mut self, q: &[f64], qd: &[f64], a: &[f64], tau: &mut [f64]);

    /// The plant's acceleration qddot from M(q) qddot + C qdot + G + F(qdot) = tau + tau_d,
    /// at the state of the last [`Plant::commanded_torque`] call (the simulator always calls
    /// the two in that order at one state, so a closed form may reuse M and N; the other
    /// methods, called in between by disturbance models, must leave that state alone).
    fn forward_dynamics(&mut self, q: &[f64], qd: &[f64], tau: &[f64], tau_d: &[f64], qdd: &mut [f64]);

    /// Inverse dynamics M(q) qddot + C(q, qdot) qdot + G(q) + F(qdot) (paper (1)).
    fn inverse_dynamics(&mut self, q: &[f64], qd: &[f64], qdd: &[f64], tau: &mut [f64]);

    /// The joint-space inertia matrix M(q) (armature included), row-major.
    fn mass_matrix(&mut self, q: &[f64], m: &mut [f64]);

    /// Solves M x = b for a mass matrix `m` returned by [`Plant::mass_matrix`].
    fn solve_mass(&mut self, m: &[f64], b: &[f64], x: &mut [f64]);
}

/// A serial chain as a plant: Featherstone's RNEA (with friction) for the command, ABA for the
/// plant, CRBA for M, over one [`Data`] workspace.
#[derive(Debug, Clone)]
pub struct ChainPlant<'a> {
    model: &'a Model,
    data: Data<f64>,
    /// tau + tau_d - F(qdot), the torque ABA sees.
    rhs: Vec<f64>,
    /// Cholesky factor of M (lower, row-major) for [`Plant::solve_mass`].
    chol: Vec<f64>,
}

impl<'a> ChainPlant<'a> {
    /// The plant of `model`, its workspace allocated once.
    pub fn new(model: &'a Model) -> Self {
        let n = model.nq();
        Self {
            model,
            data: Data::new(model),
            rhs: vec![0.0; n],
            chol: vec![0.0; n * n],
        }
    }
}

impl Plant for ChainPlant<'_> {
    fn dof(&self) -> usize {
        self.model.nq()
    }

    fn commanded_torque(&mut self, q: &[f64], qd: &[f64], a: &[f64], tau: &mut [f64]) {
        chain::inverse_dynamics(self.model, &mut self.data, q, qd, a);
        tau.copy_from_slice(&self.data.tau);
    }

    fn forward_dynamics(&mut self, q: &[f64], qd: &[f64], tau: &[f64], tau_d: &[f64], qdd: &mut [f64]) {
        // ABA leaves friction out: the plant's friction opposes the applied torque.
        chain::friction(self.model, &mut self.data, qd);
        for i in 0..self.rhs.len() {
            self.rhs[i] = tau[i] + tau_d[i] - self.data.tau[i];
        }
        chain::aba(self.model, &mut self.data, q, qd, &self.rhs);
        qdd.copy_from_slice(&self.data.qdd);
    }

    fn inverse_dynamics(&mut self, q: &[f64], qd: &[f64], qdd: &[f64], tau: &mut [f64]) {
        chain::inverse_dynamics(self.model, &mut self.data, q, qd, qdd);
        tau.copy_from_slice(&self.data.tau);
    }

    fn mass_matrix(&mut self, q: &[f64], m: &mut [f64]) {
        chain::crba(self.model, &mut self.data, q);
        m.copy_from_slice(&self.data.m);
    }

    fn solve_mass(&mut self, m: &[f64], b: &[f64], x: &mut [f64]) {
        // M is symmetric positive definite (a physical inertia plus armature): Cholesky,
        // M = L L^T, then two triangular solves. n <= ~7, so a dense factor per call is cheap
        // and needs no allocation.
        let n = b.len();
        let l = &mut self.chol;
        for i in 0..n {
            for j in 0..=i {
                let mut s = m[i * n + j];
                for k in 0..j {
                    s -= l[i * n + k] * l[j * n + k];
                }
                l[i * n + j] = if i == j { s.sqrt() } else { s / l[j * n + j] };
            }
        }
        for i in 0..n {
            let mut s = b[i];
            for k in 0..i {
                s -= l[i * n + k] * x[k];
            }
            x[i] = s / l[i * n + i];
        }
        for i in (0..n).rev() {
            let mut s = x[i];
            for k in i + 1..n {
                s -= l[k * n + i] * x[k];
            }
            x[i] = s / l[i * n + i];
        }
    }
}

/// planar3's closed form (the paper's arm) as a plant, computing exactly what
/// [`crate::simulate()`] computes: tau = M a + N, qddot = solve3(M, tau + tau_d - N) with M and N
/// shared by the command and the plant, so the n-joint simulator reproduces planar3's records
/// bit for bit.
#[derive(Debug, Clone)]
pub struct Planar3Plant<'a> {
    arm: &'a Planar3,
    m: Mat3<f64>,
    n: Vec3<f64>,
}

impl<'a> Planar3Plant<'a> {
    /// The plant of `arm`.
    pub fn new(arm: &'a Planar3) -> Self {
        Self {
            arm,
            m: [[0.0; 3]; 3],
            n: [0.0; 3],
        }
    }
}

fn v3(x: &[f64]) -> Vec3<f64> {
    [x[0], x[1], x[2]]
}

fn m3(m: &[f64]) -> Mat3<f64> {
    std::array::from_fn(|r| std::array::from_fn(|c| m[3 * r + c]))
}

impl Plant for Planar3Plant<'_> {
    fn dof(&self) -> usize {
        3
    }

    fn commanded_torque(&mut self, q: &[f64], qd: &[f64], a: &[f64], tau: &mut [f64]) {
        let (q, qd) = (v3(q), v3(qd));
        self.m = self.arm.mass_matrix(&q);
        self.n = self.arm.bias_torque(&q, &qd);
        let ma = mat_vec(&self.m, &v3(a));
        for i in 0..3 {
            tau[i] = ma[i] + self.n[i];
        }
    }

    fn forward_dynamics(&mut self, _q: &[f64], _qd: &[f64], tau: &[f64], tau_d: &[f64], qdd: &mut [f64]) {
        let rhs: Vec3<f64> = std::array::from_fn(|i| tau[i] + tau_d[i] - self.n[i]);
        qdd.copy_from_slice(&solve3(&self.m, &rhs));
    }

    fn inverse_dynamics(&mut self, q: &[f64], qd: &[f64], qdd: &[f64], tau: &mut [f64]) {
        tau.copy_from_slice(&self.arm.inverse_dynamics(&v3(q), &v3(qd), &v3(qdd)));
    }

    fn mass_matrix(&mut self, q: &[f64], m: &mut [f64]) {
        let mm = self.arm.mass_matrix(&v3(q));
        for r in 0..3 {
            m[3 * r..3 * r + 3].copy_from_slice(&mm[r]);
        }
    }

    fn solve_mass(&mut self, m: &[f64], b: &[f64], x: &mut [f64]) {
        x.copy_from_slice(&solve3(&m3(m), &v3(b)));
    }
}
