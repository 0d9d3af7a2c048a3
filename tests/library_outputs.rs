//! The library without the command line: the golden platoon study run through library
//! calls gives the same `configs.csv` and `vehicles.csv` bytes as `mixplat run` does in
//! `tests/integration/golden.rs` (same sizes and SHA-256 digests; re-minting there means
//! re-minting here). Needs only the `files` feature, so
//!
//! ```text
//! cargo test -p mixplat --no-default-features --features files --test library_outputs
//! ```
//!
//! proves that the runs give the same bytes on one thread (without `parallel`) as on the
//! rayon pool.

use mixplat::net_models::{BernoulliParams, ChannelSpec, DelaySpec, LossSpec, UniformJitterParams};
use mixplat::output::{configs_csv, vehicles_csv};
use mixplat::platoon::study::run_study;
use mixplat::{PlatoonSetup, Scenario, ScenarioKind};
use sha2::{Digest, Sha256};
use vehicles::Configuration;

/// (size in bytes, SHA-256) of the golden study's `configs.csv` and `vehicles.csv`.
const CONFIGS: (usize, &str) = (
    479,
    "c3134a4496fd802f1826e09e75afc84b28f9aede65e3275881bf252b789a956b",
);
const VEHICLES: (usize, &str) = (
    1673,
    "290108f51d1c777088dc9b6cbdc664493aff98962da2c66f32423c0d11fbd481",
);

fn digest(text: &str) -> (usize, String) {
    let hex = Sha256::digest(text.as_bytes())
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    (text.len(), hex)
}

#[test]
fn the_golden_study_gives_the_same_bytes_through_the_library() {
    // the golden file's study: braking, N = 4, 90 km/h, seed 7, 6 m/s² for at most 12 s,
    // 20 % Bernoulli loss and 0..30 ms uniform jitter
    let mut setup = PlatoonSetup::new(ScenarioKind::Braking);
    setup.cruise_speed_kmh = 90.0;
    setup.seed = 7;
    let Scenario::Braking(braking) = &mut setup.scenario else {
        panic!("a braking set-up has braking parameters");
    };
    braking.deceleration = 6.0;
    braking.max_duration_s = 12.0;
    setup.channel = ChannelSpec {
        loss: LossSpec::Bernoulli(BernoulliParams { loss: 0.2 }),
        delay: DelaySpec::UniformJitter(UniformJitterParams {
            min_s: 0.0,
            max_s: 0.03,
        }),
    };
    let configs: Vec<Configuration> = ["-PLP", "-GGL", "-AGP", "-LPG"]
        .iter()
        .map(|c| c.parse().unwrap())
        .collect();
    let result = run_study(&setup, &configs).unwrap();
    let got = (
        digest(&configs_csv(&result.configs).unwrap()),
        digest(&vehicles_csv(&result.configs).unwrap()),
    );
    let want = (
        (CONFIGS.0, CONFIGS.1.to_owned()),
        (VEHICLES.0, VEHICLES.1.to_owned()),
    );
    assert_eq!(
        got, want,
        "the library's study bytes differ from the golden ones"
    );
}
