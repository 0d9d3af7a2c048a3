//! A full N = 4 study: the 27 configurations over {P, L, G} plus the all-ACC baseline, in
//! the braking scenario, on all cores (one element = one simulation).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use mixplat::platoon::study::run_study;
use mixplat::{PlatoonSetup, ScenarioKind};
use vehicles::topology::{parse_alphabet, AllConfigurations};

fn full_n4_study(c: &mut Criterion) {
    let alphabet = parse_alphabet("PLG").expect("valid alphabet");
    let configs: Vec<_> = AllConfigurations::new(4, &alphabet).collect();
    let mut group = c.benchmark_group("study");
    for kind in [ScenarioKind::Braking, ScenarioKind::Sinusoidal] {
        let setup = PlatoonSetup::new(kind);
        // 27 configurations (the homogeneous ones double as baselines) + -AAA
        group.throughput(Throughput::Elements(configs.len() as u64 + 1));
        group.bench_function(format!("n4_plg_{kind}"), |b| {
            b.iter(|| {
                run_study(&setup, &configs)
                    .expect("valid study")
                    .configs
                    .len()
            })
        });
    }
    group.finish();
}

criterion_group!(benches, full_n4_study);
criterion_main!(benches);
