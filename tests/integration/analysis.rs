//! The linearised platoon model against the perfect-communication simulation,
//! and the known facts it must recover.

use mixplat::analysis::{
    frequency_grid, sinusoid_input, trace_amplitudes, Domain, LinearModel, ModelParams, Screen,
    ScreenWork, StateKind,
};
use mixplat::vehicles::connectivity::extended_connectivity;
use mixplat::vehicles::topology::{parse_alphabet, sample_configurations};
use mixplat::vehicles::{Configuration, ControllerKind};
use mixplat::{CommMode, PlatoonSetup, PlatoonSimulation, Scenario, ScenarioKind};
use rayon::prelude::*;

/// Oscillation length [s]: long enough for the slowest N = 8 transient (PATH, ω_n = 0.2)
/// to die out before the last 3 periods.
const DURATION_S: f64 = 60.0;

fn perfect_setup() -> PlatoonSetup {
    let mut setup = PlatoonSetup::new(ScenarioKind::Sinusoidal);
    setup.comm.mode = CommMode::Perfect;
    setup.record_trace = true;
    if let Scenario::Sinusoidal(p) = &mut setup.scenario {
        p.amplitude_kmh = 2.0;
        p.duration_s = DURATION_S;
    }
    setup
}

/// Worst relative error of the predicted acceleration amplitude over every vehicle.
fn worst_error(setup: &PlatoonSetup, config: &Configuration) -> (f64, usize) {
    let (amp, omega) = sinusoid_input(setup);
    let model =
        LinearModel::new(config, &ModelParams::from_setup(setup), Domain::Discrete).expect("model");
    let predicted = model.sinusoid(amp, omega);
    let run = PlatoonSimulation::new(setup, config).expect("setup").run();
    assert!(run.summary.collision.is_none(), "{config} collided");
    let trace = run.trace.expect("trace");
    let end = trace.time_s.last().copied().unwrap();
    let simulated = trace_amplitudes(&trace, end - 3.0 * 2.0 * std::f64::consts::PI / omega);
    let mut worst = (0.0, 0);
    for i in 0..config.len() {
        let e = (predicted.accel[i] - simulated.accel[i]).abs() / simulated.accel[i];
        if e > worst.0 {
            worst = (e, i);
        }
    }
    worst
}

#[test]
fn predicted_amplitudes_match_perfect_simulation() {
    let setup = perfect_setup();
    let plg = parse_alphabet("PLG").unwrap();
    let mut configs: Vec<Configuration> = ["-AAAAAAA", "-LLLLLLL", "-PPPPPPP"]
        .iter()
        .map(|c| c.parse().unwrap())
        .collect();
    configs.extend(sample_configurations(8, &plg, 20, 11));
    let errors: Vec<(f64, usize)> = configs.par_iter().map(|c| worst_error(&setup, c)).collect();
    let mut overall = 0.0_f64;
    for (c, &(e, i)) in configs.iter().zip(&errors) {
        assert!(e < 0.02, "{c}: V{i} amplitude off by {:.3} %", 100.0 * e);
        overall = overall.max(e);
    }
    eprintln!("worst relative amplitude error: {:.2e}", overall);
}

#[test]
fn acc_is_string_stable() {
    let config = Configuration::homogeneous(8, ControllerKind::Acc);
    let grid = frequency_grid(0.01, 30.0, 300);
    for domain in [Domain::Discrete, Domain::Continuous] {
        let model = LinearModel::new(&config, &ModelParams::default(), domain).unwrap();
        let s = model.string_stability(&grid);
        assert!(
            s.is_string_stable(1e-9),
            "{domain:?}: ratio {} at ω = {}",
            s.worst_ratio,
            s.worst_omega
        );
    }
}

#[test]
fn homogeneous_platoons_are_internally_stable() {
    for kind in ControllerKind::FOLLOWERS {
        let config = Configuration::homogeneous(8, kind);
        for domain in [Domain::Discrete, Domain::Continuous] {
            let model = LinearModel::new(&config, &ModelParams::default(), domain).unwrap();
            let sigma = model.max_real_part();
            assert!(sigma < 0.0, "{config} {domain:?}: max Re λ = {sigma}");
            assert!(model.spectral_radius() < 1.0);
        }
    }
}

/// The vehicles whose states row i of the coupling block reads (itself included).
fn read_set(model: &LinearModel, i: usize) -> Vec<usize> {
    let mut v: Vec<usize> = (0..model.states())
        .filter(|&s| model.gains[(i, s)] != 0.0)
        .map(|s| model.state_owner(s))
        .chain([i])
        .collect();
    v.sort();
    v.dedup();
    v
}

#[test]
fn ppppp_model_has_the_sparsity_of_its_c_prime() {
    let config: Configuration = "-PPPP".parse().unwrap();
    let params = ModelParams::default();
    let model = LinearModel::new(&config, &params, Domain::Discrete).unwrap();
    let cp = extended_connectivity(&config, true);
    for i in 0..5 {
        let marked: Vec<usize> = (0..5).filter(|&j| cp.uses(i, j)).collect();
        assert_eq!(read_set(&model, i), marked, "row {i}");
    }
    // rows of the state matrix owned by V_i's controller output use only C′-marked states
    for s in 0..model.states() {
        let i = model.state_owner(s);
        if model.state_index(i, StateKind::Command) == Some(s) {
            for t in 0..model.states() {
                if model.a[(s, t)] != 0.0 {
                    assert!(cp.uses(i, model.state_owner(t)), "A[{s}][{t}]");
                }
            }
        }
    }
    // one letter changed: exactly the rows whose C′ row changed, and the changed vehicle's
    // own row (its law changed even where it reads the same vehicles, e.g. P → A at V1)
    let rows = |m: &LinearModel| -> Vec<Vec<f64>> {
        (0..5)
            .map(|i| m.gains.row(i).iter().copied().collect())
            .collect()
    };
    let base_rows = rows(&model);
    for position in 1..5 {
        for letter in ['A', 'L', 'G'] {
            let mut text: Vec<char> = "-PPPP".chars().collect();
            text[position] = letter;
            let other: Configuration = text.iter().collect::<String>().parse().unwrap();
            let m = LinearModel::new(&other, &params, Domain::Discrete).unwrap();
            let cp2 = extended_connectivity(&other, true);
            let other_rows = rows(&m);
            for i in 0..5 {
                let c_changed = cp.rows()[i] != cp2.rows()[i];
                // same layout in the discrete model: rows are comparable entry by entry
                let k_changed = base_rows[i] != other_rows[i];
                assert_eq!(
                    k_changed,
                    c_changed || i == position,
                    "{other}: row {i} (C′ {} → {})",
                    cp.rows()[i],
                    cp2.rows()[i]
                );
            }
        }
    }
}

#[test]
fn screen_agrees_with_the_state_space_model() {
    let setup = PlatoonSetup::new(ScenarioKind::Sinusoidal);
    let (amp, omega) = sinusoid_input(&setup);
    let params = ModelParams::from_setup(&setup);
    let plg = parse_alphabet("PLG").unwrap();
    let screen = Screen::for_setup(16, &setup);
    let mut work = ScreenWork::default();
    let mut configs = sample_configurations(16, &plg, 10, 5);
    configs.push(Configuration::homogeneous(16, ControllerKind::Gsbl));
    for c in &configs {
        let full = LinearModel::new(c, &params, Domain::Discrete)
            .unwrap()
            .sinusoid(amp, omega);
        let fast = screen.amplitudes(c.kinds(), &mut work);
        for i in 0..16 {
            assert!((full.accel[i] - fast.accel[i]).abs() < 1e-9 * (1.0 + full.accel[i]));
            assert!(
                (full.gap[i] - fast.gap[i]).abs() < 1e-9 * (1.0 + full.gap[i]),
                "{c} V{i}"
            );
        }
        let r = screen.evaluate(c.kinds(), &mut work);
        assert!(r.max_accel.is_finite() && r.delta_a.is_finite() && r.delta_d.is_finite());
    }
}

#[test]
fn kth_configuration_follows_all_configurations_order() {
    use mixplat::analysis::config_from_index;
    use mixplat::vehicles::topology::AllConfigurations;
    let plg = parse_alphabet("PLG").unwrap();
    for (k, c) in AllConfigurations::new(5, &plg).enumerate() {
        assert_eq!(config_from_index(5, &plg, k as u64), c);
    }
    let last = config_from_index(16, &plg, 14_348_906);
    assert_eq!(last.to_string(), "-GGGGGGGGGGGGGGG");
}
