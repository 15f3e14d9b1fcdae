//! Runs f64 rnea on the Panda 1 000 000 times, for instruction counts under callgrind.
use robot::chain::{self, Chain, Data};
use std::hint::black_box;
use std::path::PathBuf;

fn main() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../robots/panda.toml");
    let m = Chain::from_file(&path).expect("panda").model;
    let mut d = Data::<f64>::new(&m);
    let q = [0.1, -0.4, 0.3, -2.0, 0.2, 1.6, 0.5];
    let qd = [0.5, -0.3, 0.2, 0.4, -0.6, 0.3, 0.1];
    let qdd = [1.0, -0.5, 0.7, 0.2, -1.1, 0.4, 0.9];
    let what = std::env::args().nth(1).unwrap_or_default();
    for _ in 0..1_000_000 {
        match what.as_str() {
            "crba" => chain::crba(&m, &mut d, black_box(&q)),
            "aba" => chain::aba(&m, &mut d, black_box(&q), black_box(&qd), black_box(&qdd)),
            _ => chain::rnea(&m, &mut d, black_box(&q), black_box(&qd), black_box(&qdd)),
        }
    }
    println!("{}", d.tau[0] + d.qdd[0] + d.m[0]);
}
