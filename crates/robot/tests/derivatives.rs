//! Exact derivatives from the generic code (num-dual) against central finite differences.
mod common;
use common::*;
use num_dual::{Dual2_64, Dual64, HyperDual64};

/// The task-space acceleration as a function of the 9 inputs (x, xdot, tau).
fn accel<T: robot::Scalar>(arm: &robot::Planar3, z: &[T; 9]) -> [T; 3] {
    let x = [z[0].clone(), z[1].clone(), z[2].clone()];
    let xd = [z[3].clone(), z[4].clone(), z[5].clone()];
    let u = [z[6].clone(), z[7].clone(), z[8].clone()];
    arm.task_acceleration(&x, &xd, &u).unwrap()
}

fn sample(seed: u64) -> [f64; 9] {
    let arm = planar3();
    let mut r = rng(seed);
    let q = random_q(&mut r, &arm);
    let x = arm.forward_kinematics(&q);
    let xd = random_vec(&mut r, 0.8);
    let u = random_vec(&mut r, 3.0);
    [x[0], x[1], x[2], xd[0], xd[1], xd[2], u[0], u[1], u[2]]
}

#[test]
fn first_derivatives_match_central_differences() {
    let arm = planar3();
    for seed in 0..50 {
        let z = sample(100 + seed);
        for k in 0..9 {
            let zd: [Dual64; 9] = std::array::from_fn(|i| {
                if i == k {
                    Dual64::from(z[i]).derivative()
                } else {
                    Dual64::from(z[i])
                }
            });
            let a = accel(&arm, &zd);
            let h = 1e-6;
            let (mut zp, mut zm) = (z, z);
            zp[k] += h;
            zm[k] -= h;
            let (ap, am) = (accel(&arm, &zp), accel(&arm, &zm));
            for i in 0..3 {
                let fd = (ap[i] - am[i]) / (2.0 * h);
                let ex = a[i].eps;
                assert!(
                    (fd - ex).abs() <= 1e-6 * (1.0 + ex.abs()),
                    "d a{i}/d z{k}: exact {ex}, fd {fd}"
                );
            }
        }
    }
}

#[test]
fn second_derivatives_match_differences_of_first_derivatives() {
    let arm = planar3();
    for seed in 0..20 {
        let z = sample(200 + seed);
        for k in 0..9 {
            for l in k..9 {
                let zh: [HyperDual64; 9] = std::array::from_fn(|i| {
                    let mut v = HyperDual64::from(z[i]);
                    if i == k {
                        v.eps1 = 1.0;
                    }
                    if i == l {
                        v.eps2 = 1.0;
                    }
                    v
                });
                let a = accel(&arm, &zh);
                // first derivative along l at z +- h e_k, by Dual64
                let d_l = |zz: [f64; 9]| {
                    let zd: [Dual64; 9] = std::array::from_fn(|i| {
                        if i == l {
                            Dual64::from(zz[i]).derivative()
                        } else {
                            Dual64::from(zz[i])
                        }
                    });
                    accel(&arm, &zd).map(|v| v.eps)
                };
                // central difference with one Richardson step: error O(h^4), since the
                // smooth Coulomb term (tanh(qdot/0.1)) has large higher derivatives
                let central = |h: f64| {
                    let (mut zp, mut zm) = (z, z);
                    zp[k] += h;
                    zm[k] -= h;
                    let (gp, gm) = (d_l(zp), d_l(zm));
                    [0, 1, 2].map(|i| (gp[i] - gm[i]) / (2.0 * h))
                };
                let (c1, c2) = (central(2e-4), central(1e-4));
                for i in 0..3 {
                    let fd = (4.0 * c2[i] - c1[i]) / 3.0;
                    let ex = a[i].eps1eps2;
                    assert!(
                        (fd - ex).abs() <= 1e-6 * (1.0 + ex.abs()),
                        "d2 a{i}/dz{k}dz{l}: exact {ex}, fd {fd}"
                    );
                }
            }
        }
        // Dual2 on the diagonal agrees with HyperDual (two independent dual types, one source)
        let zd2: [Dual2_64; 9] = std::array::from_fn(|i| {
            if i == 0 {
                Dual2_64::from(z[i]).derivative()
            } else {
                Dual2_64::from(z[i])
            }
        });
        let a2 = accel(&arm, &zd2);
        let zh: [HyperDual64; 9] = std::array::from_fn(|i| {
            let mut v = HyperDual64::from(z[i]);
            if i == 0 {
                v.eps1 = 1.0;
                v.eps2 = 1.0;
            }
            v
        });
        let ah = accel(&arm, &zh);
        for i in 0..3 {
            assert!((a2[i].v2 - ah[i].eps1eps2).abs() <= 1e-10 * (1.0 + ah[i].eps1eps2.abs()));
        }
    }
}
