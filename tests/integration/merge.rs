//! Merges at every entry point: three shards merged are one unsharded run, byte for byte,
//! every file of the folder (manifest, chunks, CSVs, worst-case table, figures), for a
//! campaign file (`mixplat sweep` + `mixplat merge`), the `worst_cases` experiment, the
//! ring campaign and both ring figure examples; an incomplete or inconsistent set of
//! shards is refused, naming the folder, and the output folder is left as it was.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

use clap::Parser as _;
use mixplat::campaign::merge::merge;
use mixplat::campaign::ring::RingCampaign;
use mixplat::campaign::{CampaignError, Shard, SweepOptions};
use mixplat::cli::ring::{RingArgs, RingCli, RingDefaults};
use mixplat::experiments::worst_cases::{run_with, WorstCasesParams};
use mixplat::ring::RingSetup;
use mixplat::ScenarioKind;

use crate::common::{file_names, mixplat_fails, mixplat_ok, quiet, TempDir};

/// Every file under `dir` (relative path → bytes); nothing for a folder that does not
/// exist.
fn folder(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
        let Ok(entries) = fs::read_dir(dir) else {
            return;
        };
        for e in entries.flatten() {
            let path = e.path();
            if path.is_dir() {
                walk(root, &path, out);
            } else {
                let name = path.strip_prefix(root).unwrap().display().to_string();
                out.insert(name, fs::read(&path).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

/// Asserts that two folders hold the same files with the same bytes.
#[track_caller]
fn assert_same_folder(merged: &Path, unsharded: &Path) {
    let (a, b) = (folder(merged), folder(unsharded));
    assert_eq!(
        a.keys().collect::<Vec<_>>(),
        b.keys().collect::<Vec<_>>(),
        "file lists"
    );
    for (name, bytes) in &a {
        assert!(bytes == &b[name], "{name} differs");
    }
}

fn paths(dirs: &[&TempDir]) -> Vec<PathBuf> {
    dirs.iter().map(|d| d.path().to_path_buf()).collect()
}

fn shard(k: usize) -> SweepOptions {
    SweepOptions {
        shard: Some(Shard::new(k, 3).unwrap()),
        ..quiet()
    }
}

#[test]
fn a_campaign_file_merged_from_three_shards_is_the_unsharded_sweep() {
    let dir = TempDir::new("merge", "campaign-file");
    let file = "scenarios/smoke_sweep.toml";
    let at = |name: &str| dir.path().join(name).to_str().unwrap().to_owned();
    mixplat_ok(&["sweep", file, "--out", &at("full"), "--quiet"]);
    for k in 1..=3 {
        let out = at(&format!("s{k}"));
        mixplat_ok(&["sweep", file, "--out", &out, "--shard", &format!("{k}/3")]);
        assert!(!Path::new(&out).join("worst_cases.csv").exists());
    }
    let shards = [at("s1"), at("s2"), at("s3")];
    // without shard 3, nothing is written and the missing shard is named
    let err = mixplat_fails(&["merge", &shards[0], &shards[1], "--out", &at("m")]);
    assert!(err.contains("shard 3/3"), "{err}");
    assert!(!dir.path().join("m").exists());
    let printed = mixplat_ok(&[
        "merge",
        &shards[0],
        &shards[1],
        &shards[2],
        "--out",
        &at("m"),
    ]);
    assert!(printed.contains("worst_delta_d"), "{printed}");
    assert!(dir.path().join("m/worst_cases.csv").exists());
    assert!(dir.path().join("m/distribution_braking_n3.svg").exists());
    assert_same_folder(&dir.path().join("m"), &dir.path().join("full"));
}

/// Braking, N = 3 over {P, L, G} and {P, L}: 9 jobs (the 4 over {P, L} among them) in 5
/// chunks of 2.
fn small_worst_cases() -> WorstCasesParams {
    WorstCasesParams {
        scenarios: vec![ScenarioKind::Braking],
        n: vec![3],
        alphabets: vec!["PLG".into(), "PL".into()],
        chunk_size: 2,
        ..WorstCasesParams::default()
    }
}

#[test]
fn the_worst_cases_experiment_merged_from_three_shards_is_the_unsharded_run() {
    worst_cases_merge(small_worst_cases());
}

#[test]
fn the_worst_cases_experiment_over_seeds_merged_from_three_shards_is_the_unsharded_run() {
    worst_cases_merge(WorstCasesParams {
        alphabets: vec!["PL".into()],
        seeds: Some(vec![1, 2]),
        ..small_worst_cases()
    });
}

/// `params` run unsharded and as three shards, merged: the same folder.
fn worst_cases_merge(params: WorstCasesParams) {
    let (full, a, b, c, out) = (
        TempDir::new("merge", "wc-full"),
        TempDir::new("merge", "wc-1"),
        TempDir::new("merge", "wc-2"),
        TempDir::new("merge", "wc-3"),
        TempDir::new("merge", "wc-out"),
    );
    let mut log = |_: &str| {};
    run_with(&params, full.path(), &quiet(), &mut log).unwrap();
    for (k, d) in [(1, &a), (2, &b), (3, &c)] {
        let o = run_with(&params, d.path(), &shard(k), &mut log).unwrap();
        assert!(!o.is_complete());
    }
    // the merge needs no parameters: the manifests record the job list and the report
    let merged = merge(&paths(&[&a, &b, &c]), out.path()).unwrap();
    assert!(merged.chunks_total >= 3);
    assert_eq!(
        file_names(&merged.files),
        [
            "configs.csv",
            "vehicles.csv",
            "worst_cases.csv",
            "distribution_braking_n3.svg"
        ]
    );
    assert_same_folder(out.path(), full.path());
    // the merged folder resumes as the experiment's own: nothing recomputed
    let again = run_with(&params, out.path(), &quiet(), &mut log).unwrap();
    assert_eq!(again.sweep.chunks_computed, 0);
    assert_same_folder(out.path(), full.path());
}

/// The ring examples' flags for a tiny ring: 600 m, 2 s + 4 s at dt = 0.1 s, chunks of
/// one run, no progress report, and `more`.
fn ring_flags(out: &Path, more: &[&str]) -> RingArgs {
    let mut argv = vec![
        "ring_example",
        "--out",
        out.to_str().unwrap(),
        "--length",
        "600",
        "--warmup",
        "2",
        "--measure",
        "4",
        "--dt",
        "0.1",
        "--compositions",
        "acc,P",
        "--n",
        "4",
        "--r",
        "0.5",
        "--chunk",
        "1",
        "--quiet",
    ];
    argv.extend_from_slice(more);
    RingCli::try_parse_from(argv).unwrap().ring
}

/// Runs `campaign(flags)` unsharded into `full` and as shards 1/3, 2/3, 3/3 into
/// `shards`, then merges those through the examples' `--merge` into `out`; asserts the
/// merged folder is the unsharded one and returns the merged campaign.
fn ring_shards_merge_to_the_unsharded_run(
    tag: &str,
    grid: &[&str],
    campaign: impl Fn(&RingArgs) -> RingCampaign,
) -> RingCampaign {
    let (full, a, b, c, out) = (
        TempDir::new("merge", &format!("{tag}-full")),
        TempDir::new("merge", &format!("{tag}-1")),
        TempDir::new("merge", &format!("{tag}-2")),
        TempDir::new("merge", &format!("{tag}-3")),
        TempDir::new("merge", &format!("{tag}-out")),
    );
    let flags = ring_flags(full.path(), grid);
    let expected = campaign(&flags);
    assert!(
        expected.chunk_count() >= 3,
        "{} chunks",
        expected.chunk_count()
    );
    let unsharded = flags.run_or_merge(&expected, full.path()).unwrap();
    assert!(unsharded.rows.is_some());
    for (k, d) in [(1, &a), (2, &b), (3, &c)] {
        let shard = format!("{k}/3");
        let mut more = grid.to_vec();
        more.extend(["--shard", shard.as_str()]);
        let f = ring_flags(d.path(), &more);
        let done = f.run_or_merge(&campaign(&f), d.path()).unwrap();
        assert!(
            done.rows.is_none(),
            "shard {shard} alone is not the campaign"
        );
    }
    let dirs = paths(&[&a, &b, &c])
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(",");
    let merging = RingCli::try_parse_from([
        "ring_example",
        "--out",
        out.path().to_str().unwrap(),
        "--merge",
        &dirs,
        "--quiet",
    ])
    .unwrap()
    .ring;
    // the grid flags are refused next to --merge
    assert!(RingCli::try_parse_from(["ring_example", "--merge", &dirs, "--seeds", "1"]).is_err());
    // the merge takes no grid flags: the manifests give the campaign
    let merged = merging
        .run_or_merge(&merging.campaign(&tiny_defaults()).unwrap(), out.path())
        .unwrap();
    assert_eq!(merged.campaign, expected);
    assert_eq!(merged.rows, unsharded.rows);
    assert_eq!(merged.files.len(), unsharded.files.len());
    assert_same_folder(out.path(), full.path());
    expected
}

/// Defaults that differ from every campaign merged: what a merge is handed must not
/// matter.
fn tiny_defaults() -> RingDefaults {
    RingDefaults {
        densities: vec![10.0],
        compositions: vec!["eidm".into()],
        n: vec![2],
        r: vec![0.1],
        seeds: vec![9],
        base: RingSetup::default(),
    }
}

#[test]
fn the_ring_campaign_merged_from_three_shards_is_the_unsharded_run() {
    let campaign = ring_shards_merge_to_the_unsharded_run(
        "ring-campaign",
        &["--densities", "20", "--seeds", "1,2"],
        |f| {
            f.campaign(&RingDefaults::spec(vec![1], RingSetup::default()))
                .unwrap()
        },
    );
    assert_eq!(campaign.figure, None);
}

#[test]
fn the_throughput_example_merged_from_three_shards_is_the_unsharded_run() {
    let campaign = ring_shards_merge_to_the_unsharded_run(
        "ring-throughput",
        &["--densities", "20,40", "--seeds", "1"],
        |f| f.throughput_campaign().unwrap(),
    );
    assert!(campaign.figure.is_some());
}

#[test]
fn the_volatility_example_merged_from_three_shards_is_the_unsharded_run() {
    let campaign = ring_shards_merge_to_the_unsharded_run(
        "ring-volatility",
        &["--densities", "20", "--seeds", "1,2"],
        |f| f.volatility_campaign().unwrap(),
    );
    assert!(campaign.figure.is_some());
}

#[test]
fn an_incomplete_or_inconsistent_set_of_shards_leaves_the_output_folder_untouched() {
    let params = small_worst_cases();
    let (a, b, c, other, out) = (
        TempDir::new("merge", "bad-1"),
        TempDir::new("merge", "bad-2"),
        TempDir::new("merge", "bad-3"),
        TempDir::new("merge", "bad-other"),
        TempDir::new("merge", "bad-out"),
    );
    let mut log = |_: &str| {};
    for (k, d) in [(1, &a), (2, &b)] {
        run_with(&params, d.path(), &shard(k), &mut log).unwrap();
    }
    // shard 3 started and stopped before computing anything (a killed or time-boxed run)
    let stopped = SweepOptions {
        max_new_chunks: Some(0),
        ..shard(3)
    };
    run_with(&params, c.path(), &stopped, &mut log).unwrap();
    // the output folder already holds a file of the user's
    fs::create_dir_all(out.path()).unwrap();
    fs::write(out.path().join("notes.txt"), "mine").unwrap();
    let before = folder(out.path());
    let untouched = |err: &CampaignError| {
        assert_eq!(folder(out.path()), before, "after {err}");
    };

    // a missing shard: its chunks and the shard are named
    let err = merge(&paths(&[&a, &b]), out.path()).unwrap_err();
    let msg = err.to_string();
    assert!(
        matches!(&err, CampaignError::MissingChunks { missing_shards, .. }
            if missing_shards == &[Shard::new(3, 3).unwrap()]),
        "{err:?}"
    );
    assert!(msg.contains("shard 3/3"), "{msg}");
    untouched(&err);

    // a shard that is not finished: its folder is named
    let err = merge(&paths(&[&a, &b, &c]), out.path()).unwrap_err();
    assert!(
        matches!(&err, CampaignError::UnfinishedShard { dir, .. } if dir == c.path()),
        "{err:?}"
    );
    let msg = err.to_string();
    assert!(
        msg.contains(&c.path().display().to_string()) && msg.contains("not finished"),
        "{msg}"
    );
    untouched(&err);

    // a shard of another job list (another seed): its folder is named
    let another = WorstCasesParams {
        seed: 2,
        ..small_worst_cases()
    };
    run_with(&another, other.path(), &shard(3), &mut log).unwrap();
    let err = merge(&paths(&[&a, &b, &other]), out.path()).unwrap_err();
    assert!(
        matches!(&err, CampaignError::Mismatch { dir, .. } if dir == other.path()),
        "{err:?}"
    );
    untouched(&err);

    // the same jobs with another report (one alphabet only): named too
    let fewer = TempDir::new("merge", "bad-fewer");
    let one_alphabet = WorstCasesParams {
        alphabets: vec!["PLG".into()],
        ..small_worst_cases()
    };
    run_with(&one_alphabet, fewer.path(), &shard(3), &mut log).unwrap();
    let err = merge(&paths(&[&a, &b, &fewer]), out.path()).unwrap_err();
    assert!(
        matches!(&err, CampaignError::DifferentOutputs { dir, .. } if dir == fewer.path()),
        "{err:?}"
    );
    untouched(&err);

    // an output folder holding another campaign is refused before anything is written
    run_with(&another, out.path(), &stopped_unsharded(), &mut log).unwrap();
    let before = folder(out.path());
    run_with(&params, c.path(), &shard(3), &mut log).unwrap();
    let err = merge(&paths(&[&a, &b, &c]), out.path()).unwrap_err();
    assert!(
        matches!(&err, CampaignError::DifferentJobs { .. }),
        "{err:?}"
    );
    assert_eq!(folder(out.path()), before);

    // a folder that holds no campaign is named
    let empty = TempDir::new("merge", "bad-empty");
    fs::create_dir_all(empty.path()).unwrap();
    let err = merge(&paths(&[&empty, &a]), out.path()).unwrap_err();
    assert!(
        matches!(&err, CampaignError::NotACampaign(dir) if dir == empty.path()),
        "{err:?}"
    );

    // once shard 3 is finished, the set merges
    let fine = TempDir::new("merge", "bad-fine");
    merge(&paths(&[&a, &b, &c]), fine.path()).unwrap();
    assert!(fine.path().join("worst_cases.csv").exists());
}

/// An unsharded run that computes nothing (it only claims its folder).
fn stopped_unsharded() -> SweepOptions {
    SweepOptions {
        max_new_chunks: Some(0),
        ..quiet()
    }
}
