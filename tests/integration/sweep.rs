//! The sweep engine: thread-count independence, resume, shards and merge (of sweep and of
//! ring campaign shard folders, which share the merge checks).

use std::fs;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::OnceLock;

use mixplat::campaign::merge::{merge, MergeOutcome, Merged};
use mixplat::campaign::ring::{jobs, run_campaign, RingCampaign};
use mixplat::campaign::sweep::{run_sweep, Shard, Sweep, SweepGroup, SweepOptions};
use mixplat::campaign::CampaignError;
use mixplat::output::{configs_csv, vehicles_csv};
use mixplat::platoon::study::run_study;
use mixplat::ring::RingSetup;
use mixplat::{PlatoonSetup, ScenarioKind};
use vehicles::topology::{parse_alphabet, AllConfigurations};

use crate::common::{quiet, with_threads, TempDir};

/// Braking, N = 3 over {P, L, G} (9) and N = 4 over {P, L} (8), in chunks of 4 jobs:
/// 17 jobs, 5 chunks, the third one spanning both groups.
fn sweep() -> Sweep {
    let setup = PlatoonSetup::new(ScenarioKind::Braking);
    let groups = vec![
        SweepGroup::new(
            setup.clone(),
            AllConfigurations::new(3, &parse_alphabet("PLG").unwrap()).collect(),
        ),
        SweepGroup::new(
            setup,
            AllConfigurations::new(4, &parse_alphabet("PL").unwrap()).collect(),
        ),
    ];
    Sweep::new(groups, 4).unwrap()
}

/// How many rows a merge of sweep folders assembled.
fn sweep_rows(merged: &MergeOutcome) -> Option<usize> {
    match &merged.merged {
        Merged::Sweep { rows, .. } => Some(rows.len()),
        Merged::Ring { .. } => None,
    }
}

/// `configs.csv` and `vehicles.csv` of a folder.
fn outputs(dir: &Path) -> (String, String) {
    (
        fs::read_to_string(dir.join("configs.csv")).unwrap(),
        fs::read_to_string(dir.join("vehicles.csv")).unwrap(),
    )
}

/// The uninterrupted 2-thread run's outputs, shared by the tests.
fn reference() -> &'static (String, String) {
    static REFERENCE: OnceLock<(String, String)> = OnceLock::new();
    REFERENCE.get_or_init(|| {
        let dir = TempDir::new("sweep", "reference");
        let outcome = with_threads(2, || run_sweep(&sweep(), dir.path(), &quiet())).unwrap();
        assert!(outcome.is_complete());
        assert_eq!(outcome.chunks_total, 5);
        assert_eq!(outcome.chunks_computed, 5);
        // 17 jobs + -AAA, -PPP, -LLL, -GGG (N = 3) + -AAA, -PPP, -LLL (N = 4), minus the
        // 5 jobs that are baselines themselves
        assert_eq!(outcome.simulations, 17 + 7 - 5);
        assert!(outcome.vehicle_updates > 3 * outcome.steps);
        outputs(dir.path())
    })
}

#[test]
fn one_thread_equals_two_threads_and_the_study() {
    let (configs, vehicles) = reference();
    let dir = TempDir::new("sweep", "one-thread");
    let outcome = with_threads(1, || run_sweep(&sweep(), dir.path(), &quiet())).unwrap();
    let (c1, v1) = outputs(dir.path());
    assert_eq!(&c1, configs);
    assert_eq!(&v1, vehicles);
    assert_eq!(c1.lines().count(), 1 + 17);
    assert_eq!(v1.lines().count(), 1 + 9 * 2 + 8 * 3);
    // the in-memory rows are the files' rows
    let rows = outcome.rows.unwrap();
    assert_eq!(configs_csv(&rows).unwrap(), c1);
    // and the same numbers as the study of each group
    let s = sweep();
    let mut study_rows = Vec::new();
    for g in s.groups() {
        study_rows.extend(run_study(&g.setup, &g.configs).unwrap().configs);
    }
    assert_eq!(configs_csv(&study_rows).unwrap(), c1);
    assert_eq!(vehicles_csv(&study_rows).unwrap(), v1);
}

#[test]
fn an_interrupted_sweep_resumes_to_the_same_files() {
    let dir = TempDir::new("sweep", "resume");
    let stopped = SweepOptions {
        max_new_chunks: Some(1),
        ..quiet()
    };
    let first = run_sweep(&sweep(), dir.path(), &stopped).unwrap();
    assert!(!first.is_complete());
    assert_eq!((first.chunks_computed, first.chunks_reused), (1, 0));
    assert!(!dir.path().join("configs.csv").exists());
    assert!(dir.path().join("chunks/chunk-000000.csv").exists());
    assert!(!dir.path().join("chunks/chunk-000001.csv").exists());

    // what a kill -9 in the middle of `write_atomic` leaves behind
    let stale = dir.path().join("chunks/.chunk-000001.csv.4242.0.tmp");
    fs::write(&stale, "braking,3,-P").unwrap();
    let second = run_sweep(&sweep(), dir.path(), &quiet()).unwrap();
    assert!(!stale.exists());
    assert!(second.is_complete());
    assert_eq!((second.chunks_computed, second.chunks_reused), (4, 1));
    assert_eq!(&outputs(dir.path()), reference());

    // a corrupt (truncated) chunk and a chunk without its vehicles file are recomputed
    let (c2, _) = (
        dir.path().join("chunks/chunk-000002.csv"),
        dir.path().join("chunks/chunk-000002-vehicles.csv"),
    );
    let text = fs::read_to_string(&c2).unwrap();
    fs::write(&c2, &text[..text.len() - 7]).unwrap();
    fs::remove_file(dir.path().join("chunks/chunk-000004-vehicles.csv")).unwrap();
    let third = run_sweep(&sweep(), dir.path(), &quiet()).unwrap();
    assert_eq!((third.chunks_computed, third.chunks_reused), (2, 3));
    assert_eq!(&outputs(dir.path()), reference());
    assert_eq!(fs::read_to_string(&c2).unwrap(), text);

    // a different job list into the same folder is an error, not a mix
    let other = Sweep::new(
        vec![SweepGroup::new(
            PlatoonSetup::new(ScenarioKind::Braking),
            AllConfigurations::new(3, &parse_alphabet("PL").unwrap()).collect(),
        )],
        4,
    )
    .unwrap();
    let err = run_sweep(&other, dir.path(), &quiet()).unwrap_err();
    assert!(
        matches!(err, CampaignError::DifferentJobs { .. }),
        "{err:?}"
    );
    assert!(err.to_string().contains("different job list"), "{err}");
    // nothing temporary is left behind
    for entry in fs::read_dir(dir.path().join("chunks")).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!name.ends_with(".tmp"), "{name}");
    }
}

#[test]
fn merged_shards_equal_the_unsharded_run() {
    let (s1, s2, s3) = (
        TempDir::new("sweep", "shard1"),
        TempDir::new("sweep", "shard2"),
        TempDir::new("sweep", "shard1-again"),
    );
    let shard = |k: usize| SweepOptions {
        shard: Some(Shard::new(k, 2).unwrap()),
        ..quiet()
    };
    let a = run_sweep(&sweep(), s1.path(), &shard(1)).unwrap();
    assert!(!a.is_complete());
    assert_eq!(a.chunks_computed, 3); // chunks 0, 2, 4
    assert!(s1.path().join("shard-1-of-2.done").exists());
    let b = run_sweep(&sweep(), s2.path(), &shard(2)).unwrap();
    assert_eq!(b.chunks_computed, 2); // chunks 1, 3

    // a missing shard is named
    let out = TempDir::new("sweep", "merged");
    let err = merge(&[s1.path().to_path_buf()], out.path()).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, CampaignError::MissingChunks { ref missing, .. } if missing == &[1, 3]));
    assert!(
        msg.contains("chunk-000001") && msg.contains("chunk-000003") && msg.contains("shard 2/2"),
        "{msg}"
    );
    // the same folder twice, or the same shard in two folders, is rejected
    let err = merge(
        &[s1.path().into(), s2.path().into(), s1.path().into()],
        out.path(),
    )
    .unwrap_err();
    assert!(matches!(err, CampaignError::DuplicateFolder(_)), "{err:?}");
    run_sweep(&sweep(), s3.path(), &shard(1)).unwrap();
    let err = merge(
        &[s1.path().into(), s2.path().into(), s3.path().into()],
        out.path(),
    )
    .unwrap_err();
    let msg = err.to_string();
    assert!(
        matches!(err, CampaignError::DuplicateChunk { chunk: 0, .. }),
        "{err:?}"
    );
    assert!(
        msg.contains("chunk-000000") && msg.contains("given twice"),
        "{msg}"
    );
    assert!(!out.path().join("configs.csv").exists());

    // the merge of both shards is the unsharded output
    let merged = merge(&[s1.path().into(), s2.path().into()], out.path()).unwrap();
    assert_eq!(sweep_rows(&merged), Some(17));
    assert_eq!(&outputs(out.path()), reference());
    // and the merged folder is a complete sweep folder: a rerun computes nothing
    let again = run_sweep(&sweep(), out.path(), &quiet()).unwrap();
    assert_eq!((again.chunks_computed, again.chunks_reused), (0, 5));
    assert_eq!(&outputs(out.path()), reference());

    // shards sharing one folder complete it themselves
    let shared = TempDir::new("sweep", "shared");
    run_sweep(&sweep(), shared.path(), &shard(2)).unwrap();
    let last = run_sweep(&sweep(), shared.path(), &shard(1)).unwrap();
    assert!(last.is_complete());
    assert_eq!(&outputs(shared.path()), reference());
}

#[test]
fn shard_strings_are_checked() {
    let s: Shard = "3/4".parse().unwrap();
    assert_eq!(s, Shard { index: 3, count: 4 });
    assert_eq!(s.to_string(), "3/4");
    assert!(s.owns(2) && s.owns(6) && !s.owns(3));
    for (bad, needle) in [
        ("0/4", "1-based"),
        ("5/4", "1..=4"),
        ("1/0", "at least 1"),
        ("2", "K/M"),
        ("a/4", "K is not"),
    ] {
        let err = bad.parse::<Shard>().unwrap_err().to_string();
        assert!(err.contains(needle) && err.contains(bad), "{bad}: {err}");
    }
    assert!(matches!(
        Sweep::new(Vec::new(), 4),
        Err(CampaignError::Empty)
    ));
    assert!(matches!(
        Sweep::new(vec![SweepGroup::new(PlatoonSetup::default(), vec![])], 4),
        Err(CampaignError::EmptyGroup(0))
    ));
}

/// Shard `k` of 2.
fn half(k: usize) -> SweepOptions {
    SweepOptions {
        shard: Some(Shard::new(k, 2).unwrap()),
        ..quiet()
    }
}

/// Braking, N = 3 over {P, L}: 4 jobs in chunks of `chunk_size`.
fn small_sweep(chunk_size: usize) -> Sweep {
    let configs = AllConfigurations::new(3, &parse_alphabet("PL").unwrap()).collect();
    let group = SweepGroup::new(PlatoonSetup::new(ScenarioKind::Braking), configs);
    Sweep::new(vec![group], chunk_size).unwrap()
}

#[test]
fn merging_another_sweep_a_torn_chunk_or_a_foreign_folder_is_refused() {
    let (a, b, c, out) = (
        TempDir::new("sweep", "mix-a"),
        TempDir::new("sweep", "mix-b"),
        TempDir::new("sweep", "mix-c"),
        TempDir::new("sweep", "mix-out"),
    );
    run_sweep(&small_sweep(2), a.path(), &half(1)).unwrap();
    // another chunking is another job list
    run_sweep(&small_sweep(1), b.path(), &half(2)).unwrap();
    let dirs: Vec<PathBuf> = vec![a.path().into(), b.path().into()];
    let err = merge(&dirs, out.path()).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, CampaignError::Mismatch { .. }), "{err:?}");
    assert!(
        msg.contains("different sweeps")
            && msg.contains(&a.path().display().to_string())
            && msg.contains(&b.path().display().to_string())
            && msg.contains(small_sweep(1).jobs_hash())
            && msg.contains(small_sweep(2).jobs_hash()),
        "{msg}"
    );

    // a torn chunk is named, with what to do
    run_sweep(&small_sweep(2), c.path(), &half(2)).unwrap();
    let torn = c.path().join("chunks/chunk-000001.csv");
    let text = fs::read_to_string(&torn).unwrap();
    fs::write(&torn, &text[..text.len() / 2]).unwrap();
    let dirs: Vec<PathBuf> = vec![a.path().into(), c.path().into()];
    let err = merge(&dirs, out.path()).unwrap_err();
    assert!(
        matches!(&err, CampaignError::CorruptChunk { path, .. } if *path == torn),
        "{err:?}"
    );
    assert!(err.to_string().contains("rerun that shard"), "{err}");

    // a chunk whose header does not match its schema is named, with the column
    fs::write(&torn, &text).unwrap();
    let vehicles = c.path().join("chunks/chunk-000001-vehicles.csv");
    let vtext = fs::read_to_string(&vehicles).unwrap();
    fs::write(&vehicles, vtext.replacen(",min_gap,", ",gap,", 1)).unwrap();
    let err = merge(&dirs, out.path()).unwrap_err();
    let msg = err.to_string();
    assert!(
        matches!(&err, CampaignError::CorruptChunk { .. }),
        "{err:?}"
    );
    assert!(
        msg.contains(&vehicles.display().to_string()) && msg.contains("`gap`"),
        "{msg}"
    );

    // a folder without a manifest is not a sweep folder
    fs::remove_file(c.path().join("sweep.json")).unwrap();
    let err = merge(&dirs, out.path()).unwrap_err();
    assert!(
        matches!(&err, CampaignError::NoManifest { path, .. } if *path == c.path().join("sweep.json")),
        "{err:?}"
    );
    assert!(err.to_string().contains("no sweep manifest"), "{err}");
    assert!(matches!(
        merge(&[], out.path()),
        Err(CampaignError::NoInputs)
    ));
    assert!(!out.path().join("configs.csv").exists());

    // rerun, the shard is whole again and the merge goes through
    run_sweep(&small_sweep(2), c.path(), &half(2)).unwrap();
    let merged = merge(&dirs, out.path()).unwrap();
    assert_eq!(sweep_rows(&merged), Some(4));
}

/// eidm and acc at 20 veh/km, seeds 1 to 3, on a short ring: 6 jobs in 3 chunks of 2.
fn small_campaign(dt_s: f64) -> RingCampaign {
    let base = RingSetup {
        length_m: 1000.0,
        warmup_s: 2.0,
        measure_s: 4.0,
        dt_s,
        ..RingSetup::default()
    };
    let comps = ["eidm", "acc"].map(String::from);
    let mut c = RingCampaign::new(base, jobs(&[20.0], &comps, &[], &[], &[1, 2, 3]).unwrap());
    c.chunk_size = 2;
    c
}

#[test]
fn ring_shard_folders_merge_under_the_sweep_checks() {
    let campaign = small_campaign(0.1);
    let (full, a, b, again, other, out) = (
        TempDir::new("sweep", "ring-full"),
        TempDir::new("sweep", "ring-a"),
        TempDir::new("sweep", "ring-b"),
        TempDir::new("sweep", "ring-a-again"),
        TempDir::new("sweep", "ring-other"),
        TempDir::new("sweep", "ring-out"),
    );
    run_campaign(&campaign, full.path(), &quiet()).unwrap();
    for (dir, k) in [(&a, 1), (&b, 2), (&again, 1)] {
        run_campaign(&campaign, dir.path(), &half(k)).unwrap();
    }
    let merge = |dirs: &[&TempDir]| {
        let dirs: Vec<PathBuf> = dirs.iter().map(|d| d.path().to_path_buf()).collect();
        merge(&dirs, out.path())
    };

    // a missing shard: its chunks are named
    let err = merge(&[&a]).unwrap_err();
    assert!(
        matches!(&err, CampaignError::MissingChunks { missing, .. } if missing == &[1]),
        "{err:?}"
    );
    // the same folder twice, or the same shard in two folders
    let err = merge(&[&a, &b, &a]).unwrap_err();
    assert!(matches!(err, CampaignError::DuplicateFolder(_)), "{err:?}");
    let err = merge(&[&a, &b, &again]).unwrap_err();
    let msg = err.to_string();
    assert!(
        matches!(err, CampaignError::DuplicateChunk { chunk: 0, .. }),
        "{err:?}"
    );
    assert!(
        msg.contains("ring-000000") && msg.contains("given twice"),
        "{msg}"
    );
    // the same jobs under another base set-up are another campaign, named as such
    run_campaign(&small_campaign(0.05), other.path(), &half(2)).unwrap();
    let err = merge(&[&a, &other]).unwrap_err();
    let msg = err.to_string();
    assert!(
        matches!(&err, CampaignError::Mismatch { dir, .. } if dir == other.path()),
        "{err:?}"
    );
    assert!(
        msg.contains("another ring campaign") && msg.contains(&other.path().display().to_string()),
        "{msg}"
    );
    assert!(matches!(merge(&[]), Err(CampaignError::NoInputs)));
    assert!(!out.path().join("runs.csv").exists());

    // both shards: the unsharded bytes
    let files = merge(&[&a, &b]).unwrap().files;
    assert_eq!(
        files,
        ["runs.csv", "volatility.csv"].map(|f| out.path().join(f))
    );
    for f in ["runs.csv", "volatility.csv"] {
        assert_eq!(
            fs::read(out.path().join(f)).unwrap(),
            fs::read(full.path().join(f)).unwrap(),
            "{f}"
        );
    }
    // the merged folder is a complete campaign folder: resuming it computes nothing and
    // rewrites the same bytes, and it merges again on its own
    let resumed = run_campaign(&campaign, out.path(), &quiet()).unwrap();
    assert_eq!(resumed.chunks_computed, 0);
    assert_eq!(resumed.chunks_reused, resumed.chunks_total);
    let again_out = TempDir::new("sweep", "ring-out-again");
    mixplat::campaign::merge::merge(&[out.path().to_path_buf()], again_out.path()).unwrap();
    for f in ["runs.csv", "volatility.csv", "ring.json"] {
        assert_eq!(
            fs::read(out.path().join(f)).unwrap(),
            fs::read(full.path().join(f)).unwrap(),
            "{f}"
        );
        assert_eq!(
            fs::read(again_out.path().join(f)).unwrap(),
            fs::read(full.path().join(f)).unwrap(),
            "{f}"
        );
    }

    // a chunk cut short between its two files, or torn, is named
    let runs = b.path().join("chunks/ring-000001-runs.csv");
    let text = fs::read_to_string(&runs).unwrap();
    fs::remove_file(&runs).unwrap();
    let err = merge(&[&a, &b]).unwrap_err();
    assert!(
        matches!(&err, CampaignError::CorruptChunk { path, .. } if *path == runs),
        "{err:?}"
    );
    fs::write(&runs, &text[..text.len() - 3]).unwrap();
    let err = merge(&[&a, &b]).unwrap_err();
    assert!(
        matches!(&err, CampaignError::CorruptChunk { path, .. } if *path == runs),
        "{err:?}"
    );
    assert!(err.to_string().contains("rerun that shard"), "{err}");

    // a header that does not match the schema is named, with the column, in either file
    fs::write(&runs, text.replacen(",seed,", ",seeds,", 1)).unwrap();
    let err = merge(&[&a, &b]).unwrap_err();
    assert!(
        matches!(&err, CampaignError::CorruptChunk { path, .. } if *path == runs),
        "{err:?}"
    );
    assert!(err.to_string().contains("`seeds`"), "{err}");
    fs::write(&runs, &text).unwrap();
    let volatility = b.path().join("chunks/ring-000001-volatility.csv");
    let vtext = fs::read_to_string(&volatility).unwrap();
    fs::write(&volatility, vtext.replacen(",kind,", ",type,", 1)).unwrap();
    let err = merge(&[&a, &b]).unwrap_err();
    assert!(
        matches!(&err, CampaignError::CorruptChunk { path, .. } if path == &volatility),
        "{err:?}"
    );
    assert!(err.to_string().contains("`type`"), "{err}");
}

/// A stop check that says stop from its `k + 1`-th question on, counting them.
fn stop_after(k: usize) -> (mixplat::stop::StopCheck, std::sync::Arc<AtomicUsize>) {
    let asked = std::sync::Arc::new(AtomicUsize::new(0));
    let counter = asked.clone();
    let stop = mixplat::stop::StopCheck::new(move || counter.fetch_add(1, Ordering::SeqCst) >= k);
    (stop, asked)
}

/// Every file of `dir` and its `chunks/`, by name.
fn files_in(dir: &Path) -> Vec<String> {
    let mut names = Vec::new();
    for d in [dir.to_path_buf(), dir.join("chunks")] {
        if let Ok(entries) = fs::read_dir(&d) {
            for e in entries.flatten() {
                if e.path().is_file() {
                    names.push(e.file_name().to_string_lossy().into_owned());
                }
            }
        }
    }
    names.sort();
    names
}

/// A sweep stopped by its caller after some jobs returns `Cancelled`, writes no final
/// file and no torn chunk, and resumes to the bytes of an uninterrupted run.
#[test]
fn a_stopped_sweep_returns_cancelled_and_resumes_to_the_same_files() {
    let dir = TempDir::new("sweep", "stopped");
    // one thread: each chunk asks once, then once per job (4 jobs a chunk): the 11th
    // question falls in the third chunk begun
    let (stop, asked) = stop_after(10);
    let options = SweepOptions {
        stop: Some(stop),
        ..quiet()
    };
    let err = with_threads(1, || run_sweep(&sweep(), dir.path(), &options)).unwrap_err();
    assert!(matches!(err, CampaignError::Cancelled(_)), "{err:?}");
    assert!(err.to_string().contains("stopped on request"), "{err}");
    assert!(asked.load(Ordering::SeqCst) > 10);
    let files = files_in(dir.path());
    assert!(
        !files
            .iter()
            .any(|f| f == "configs.csv" || f == "vehicles.csv"),
        "{files:?}"
    );
    assert!(!files.iter().any(|f| f.ends_with(".tmp")), "{files:?}");
    // whole chunks only (each with its vehicles), and not all of them
    let chunks: Vec<&String> = files
        .iter()
        .filter(|f| f.starts_with("chunk-") && !f.ends_with("-vehicles.csv"))
        .collect();
    for c in &chunks {
        let vehicles = c.replace(".csv", "-vehicles.csv");
        assert!(files.contains(&vehicles), "{files:?}");
    }
    assert!((1..5).contains(&chunks.len()), "{files:?}");
    let resumed = run_sweep(&sweep(), dir.path(), &quiet()).unwrap();
    assert_eq!(resumed.chunks_reused, chunks.len());
    assert_eq!(resumed.chunks_computed, 5 - chunks.len());
    assert_eq!(&outputs(dir.path()), reference());
    // a check that never says stop changes nothing
    let never = TempDir::new("sweep", "never-stopped");
    let options = SweepOptions {
        stop: Some(mixplat::stop::StopCheck::new(|| false)),
        ..quiet()
    };
    run_sweep(&sweep(), never.path(), &options).unwrap();
    assert_eq!(&outputs(never.path()), reference());
}

/// A ring campaign is stopped inside a run (between its slices): `Cancelled`, and no
/// `runs.csv`.
#[test]
fn a_stopped_ring_campaign_returns_cancelled_without_runs_csv() {
    let dir = TempDir::new("sweep", "ring-stopped");
    // chunk 0 asks once, then its first run once per slice: stop in that run
    let (stop, _) = stop_after(5);
    let options = SweepOptions {
        stop: Some(stop),
        ..quiet()
    };
    let campaign = small_campaign(0.1);
    let err = with_threads(1, || run_campaign(&campaign, dir.path(), &options)).unwrap_err();
    assert!(matches!(err, CampaignError::Cancelled(_)), "{err:?}");
    let files = files_in(dir.path());
    assert!(
        !files
            .iter()
            .any(|f| f.starts_with("runs") || f.starts_with("volatility")),
        "{files:?}"
    );
    assert!(!files.iter().any(|f| f.starts_with("chunk-")), "{files:?}");
    let done = run_campaign(&campaign, dir.path(), &quiet()).unwrap();
    assert_eq!(done.rows.map(|r| r.len()), Some(6));
}
