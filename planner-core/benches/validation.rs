//! Criterion medians of a mission's validation at load: the flood fill of the free space
//! (docs/design.md §14), alone on its worst grid (80 small boxes scattered so that no two
//! share a wall: 161³ cells), and whole missions parsed and validated
//! (`Mission::from_toml_str`): the paper's q09, the city block and the dense block.
//!
//! ```text
//! cargo bench -p planner-core --features solver --bench validation
//! ```

use core::time::Duration;
use criterion::{criterion_group, criterion_main, Criterion};
use planner_core::free_space::Reach;
use planner_core::geometry::{Cuboid, Point};
use planner_core::mission::Mission;
use std::hint::black_box;

/// 80 boxes of 1 m on a 5 m lattice, each offset by a fraction of a metre of its own, so that
/// no two share a wall on any axis: 162 walls per axis.
fn scattered() -> Vec<Cuboid> {
    (0..80)
        .map(|n| {
            let f = n as f64;
            let at = Point::new(
                10.0 + 5.0 * (n % 9) as f64 + 0.011 * f,
                10.0 + 5.0 * (n / 9 % 9) as f64 + 0.013 * f,
                10.0 + 5.0 * (n / 81) as f64 + 0.017 * f,
            );
            Cuboid::new(at, at + nalgebra::Vector3::new(1.0, 1.0, 1.0)).expect("a box")
        })
        .collect()
}

fn validation(c: &mut Criterion) {
    let mut group = c.benchmark_group("validation");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(100))
        .measurement_time(Duration::from_secs(5));
    let envelope = Cuboid::new(Point::zeros(), Point::new(100.0, 100.0, 60.0)).expect("a box");
    let solids = scattered();
    let start = Point::new(1.0, 1.0, 1.0);
    group.bench_function("flood/80-scattered-boxes", |b| {
        b.iter(|| {
            Reach::with(&start, &envelope, black_box(&solids), |r| {
                r.reaches(&Cuboid {
                    min: Point::new(99.0, 99.0, 59.0),
                    max: Point::new(100.0, 100.0, 60.0),
                })
            })
            .expect("within the cells allowed")
        })
    });
    for name in ["paper-q09", "city-block", "own-dense-block"] {
        let path = format!("{}/../missions/{name}.toml", env!("CARGO_MANIFEST_DIR"));
        let text = std::fs::read_to_string(&path).expect("a mission file");
        group.bench_function(format!("load/{name}"), |b| {
            b.iter(|| Mission::from_toml_str(black_box(&text)).expect("a valid mission"))
        });
    }
    group.finish();
}

criterion_group!(benches, validation);
criterion_main!(benches);
