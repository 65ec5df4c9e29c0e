//! Criterion medians of the rehearsal ([`planner_core::rehearsal::choose`]): every candidate
//! flown on the nominal model with `host-sim plan`'s settings (2000 nodes per window, visits
//! 1 mm inside their regions), for the one-face missions and paper-q07. paper-q09 takes
//! about 25 s per rehearsal: `REHEARSAL_Q09=1` adds it.
//!
//! ```text
//! cargo bench -p planner-core --features solver --bench rehearsal
//! ```

use core::time::Duration;
use criterion::{criterion_group, criterion_main, Criterion};
use planner_core::horizon::HorizonSettings;
use planner_core::mission::Mission;
use planner_core::rehearsal::choose;
use std::hint::black_box;

fn rehearsals(c: &mut Criterion) {
    let settings = HorizonSettings {
        visit_margin_m: 1e-3,
        max_nodes: 2000,
        ..HorizonSettings::default()
    };
    let mut names = vec![
        "paper-face-front",
        "paper-face-side",
        "paper-face-above",
        "paper-q07",
    ];
    if std::env::var_os("REHEARSAL_Q09").is_some() {
        names.push("paper-q09");
    }
    let mut group = c.benchmark_group("rehearsal");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(100))
        .measurement_time(Duration::from_secs(10));
    for name in names {
        let path = format!("{}/../missions/{name}.toml", env!("CARGO_MANIFEST_DIR"));
        let mission = Mission::load(&path).expect("a paper mission");
        let steps = 2 * usize::from(mission.horizon_steps);
        // A bench of a failed rehearsal measures nothing: the chosen flight must hold the
        // goal with every target visited.
        let choice = choose(&mission, &settings, steps).expect("a rehearsal");
        let chosen = choice.rehearsals[choice.chosen_index].rehearsal;
        assert!(chosen.goal_step.is_some(), "{name}: {chosen:?}");
        group.bench_function(name, |b| {
            b.iter(|| black_box(choose(&mission, &settings, steps).map(|c| c.chosen_index)))
        });
    }
    group.finish();
}

criterion_group!(benches, rehearsals);
criterion_main!(benches);
