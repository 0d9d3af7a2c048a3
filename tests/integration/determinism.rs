//! Same configuration and seed → bit-identical outputs.

use mixplat::report::{configs_csv, vehicles_csv};
use mixplat::study::run_study;
use mixplat::{PlatoonSetup, ScenarioKind};
use vehicles::topology::{parse_alphabet, AllConfigurations};

#[test]
fn same_seed_gives_identical_csv() {
    let configs: Vec<_> = AllConfigurations::new(3, &parse_alphabet("PLG").unwrap()).collect();
    let setup = PlatoonSetup {
        seed: 42,
        ..PlatoonSetup::new(ScenarioKind::Braking)
    };
    let a = run_study(&setup, &configs).unwrap();
    let b = run_study(&setup, &configs).unwrap();
    assert_eq!(
        configs_csv(&a.configs).unwrap(),
        configs_csv(&b.configs).unwrap()
    );
    assert_eq!(
        vehicles_csv(&a.configs).unwrap(),
        vehicles_csv(&b.configs).unwrap()
    );
    // a different seed changes the beacon phases, and so the numbers
    let c = run_study(&PlatoonSetup { seed: 43, ..setup }, &configs).unwrap();
    assert_ne!(
        vehicles_csv(&a.configs).unwrap(),
        vehicles_csv(&c.configs).unwrap()
    );
}
