//! Runs the gas benchmark (prints only; ignored by default):
//! `cargo test --release --test gas_bench -- --ignored --nocapture`

#[test]
#[ignore]
fn gas_bench() {
    hotbed::bench::gas::bench(200, true);
}

/// Only the paper's 30 x 2 x 80 grid (quick profiling run).
#[test]
#[ignore]
fn gas_bench_bubble_grid() {
    hotbed::bench::gas::bench_grid([30, 2, 80], [0.21, 0.015, 0.6], 2.5e-5, 400);
}

/// A short run on 30 x 2 x 80 for instruction-count profiling
/// (`valgrind --tool=callgrind <test binary> --ignored gas_bench_profile`).
#[test]
#[ignore]
fn gas_bench_profile() {
    hotbed::bench::gas::bench_grid([30, 2, 80], [0.21, 0.015, 0.6], 2.5e-5, 40);
}
