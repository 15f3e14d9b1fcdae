//! The in-process query time that `scripts/bench-python` compares the Python binding with:
//! `deform::Session::answer` (and `query::answer`, which adds the header) on the README's
//! paper-deform query, timed one call at a time like the Python side; prints medians in µs.
//!
//! `cargo run --release -p query --example answer_time -- [CALLS]`

use std::path::Path;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let calls: usize = std::env::args().nth(1).map_or(Ok(2000), |s| s.parse())?;
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let (robot, library) = (
        root.join("configs/planar3.toml"),
        root.join("trajectories/planar3.lib"),
    );
    let goal = [-0.23, 0.56, 0.64, -0.53, 0.66, 0.03];
    let session = query::open_session(&robot, &library, &goal, None)?;
    let request = deform::Request::new(deform::Goal::to_end(goal).with_motion_time(1.0));
    // warm: the entry read and prepared once, caches filled
    for _ in 0..50 {
        assert!(session.answer(&request)?.report.feasible);
    }
    let time = |f: &dyn Fn()| -> f64 {
        let t = Instant::now();
        f();
        t.elapsed().as_secs_f64() * 1e6
    };
    let mut answer = Vec::with_capacity(calls);
    let mut described = Vec::with_capacity(calls);
    for _ in 0..calls {
        answer.push(time(&|| {
            std::hint::black_box(session.answer(&request).expect("answers"));
        }));
        described.push(time(&|| {
            std::hint::black_box(query::answer(&session, &request, &robot, &library).expect("answers"));
        }));
    }
    println!("Session::answer median_us {:.1}", median(answer));
    println!("query::answer median_us {:.1}", median(described));
    Ok(())
}
