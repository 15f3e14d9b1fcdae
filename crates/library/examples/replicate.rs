//! Builds a large library for benchmarks: the entries of a baked library repeated (with
//! distinct names and end states shifted by a few millimetres) up to a count.
//!
//! `cargo run --release -p library --example replicate -- IN.lib COUNT OUT.lib`

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 4 {
        eprintln!("usage: replicate IN.lib COUNT OUT.lib");
        std::process::exit(2);
    }
    let lib = library::read(std::path::Path::new(&args[1])).unwrap_or_else(|e| {
        eprintln!("replicate: {e}");
        std::process::exit(2)
    });
    let count: usize = args[2].parse().expect("COUNT is a whole number");
    let mut out = lib.clone();
    out.entries.clear();
    for k in 0..count {
        let mut e = lib.entries[k % lib.entries.len()].clone();
        let copy = k / lib.entries.len();
        e.name = format!("{}#{copy}", e.name);
        // a different end state per copy, so that the nearest-entry search has real work
        e.problem.end[0] += 1e-3 * copy as f64;
        out.entries.push(e);
    }
    library::write(std::path::Path::new(&args[3]), &out).unwrap_or_else(|e| {
        eprintln!("replicate: {e}");
        std::process::exit(1)
    });
}
