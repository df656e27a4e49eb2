use super::*;
use crate::bench::json::tests_support::{noisy, synthetic};
use crate::bench::stats::Rng;

/// A fresh, empty folder under the system's temporary folder.
pub(crate) fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("loupe-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Files one result.
pub(crate) fn add(
    store: &Path,
    b: &BenchFile,
    source: &str,
    date: (i64, String),
    replace: bool,
) -> Result<Vec<(SeriesKey, Filed)>, StoreError> {
    add_all(store, &[(source.to_string(), b.clone(), date)], replace)
}

/// A synthetic result of "plain" and its variant "plain-box" at `commit`.
pub(crate) fn result_at(rng: &mut Rng, commit: &str, plain_ms: f64) -> BenchFile {
    let mut b = synthetic(&[("plain", noisy(rng, 12, plain_ms)), ("plain-box", noisy(rng, 12, plain_ms * 1.4))]);
    b.git_commit = commit.into();
    b
}

/// A store of 12 commits of plain and plain-box; plain's times are
/// multiplied by `step` from commit 8 on.
pub(crate) fn small_store(dir: &Path, step: f64) {
    let mut rng = Rng::new(12);
    for i in 0..12 {
        let ms = if i >= 8 { 10.0 * step } else { 10.0 };
        let b = result_at(&mut rng, &format!("{i:02}{}", "c0ffee".repeat(6)), ms);
        add(dir, &b, &format!("r{i}.json"), (1_700_000_000 + i * 3600, format!("2023-11-14T{i:02}:00:00Z")), false)
            .unwrap();
    }
}

fn date(i: i64) -> (i64, String) {
    (1_700_000_000 + i * 3600, format!("2023-11-14T{:02}:00:00+00:00", i % 24))
}

#[test]
fn results_are_filed_by_key_and_commit_and_load_in_commit_order() {
    let store = temp_dir("store-order");
    let mut rng = Rng::new(4);
    // Filed out of order: the store sorts by the commits' dates.
    for (i, c) in [(2, "cc"), (0, "aa"), (1, "bb")] {
        let b = result_at(&mut rng, c, 10.0 + i as f64);
        let filed = add(&store, &b, &format!("{c}.json"), date(i), false).unwrap();
        assert_eq!(filed.len(), 2);
        assert!(filed.iter().all(|f| f.1 == Filed::New));
    }
    let all = load(&store).unwrap();
    assert_eq!(all.len(), 2, "one series per scenario");
    let plain = all.iter().find(|s| s.key.scenario == "plain").unwrap();
    assert_eq!(plain.entries.iter().map(|e| e.commit.as_str()).collect::<Vec<_>>(), ["aa", "bb", "cc"]);
    assert!(plain.entries[0].ratios.is_empty());
    let boxed = all.iter().find(|s| s.key.scenario == "plain-box").unwrap();
    assert_eq!(boxed.key.base.as_deref(), Some("plain"));
    assert!(boxed.entries[0].ratios.contains_key("raycast"), "the variant keeps its ratios to the base");
    assert!(plain.dir.join("commits/bb.json").is_file() && plain.dir.join("key.json").is_file());
    // The same result again changes nothing; another one for the same commit is refused.
    let again = result_at(&mut Rng::new(99), "aa", 10.0);
    let e = add(&store, &again, "again.json", date(0), false).unwrap_err().to_string();
    assert!(e.contains("again.json") && e.contains("/ phantom / plain") && e.contains("commit aa"), "{e}");
    assert!(add(&store, &again, "again.json", date(0), true).unwrap().iter().all(|f| f.1 == Filed::Replaced));
    assert!(add(&store, &again, "again.json", date(0), false).unwrap().iter().all(|f| f.1 == Filed::Unchanged));
    let _ = std::fs::remove_dir_all(&store);
}

#[test]
fn a_mismatched_result_is_refused_naming_the_key_and_leaves_the_store_alone() {
    let store = temp_dir("store-mismatch");
    let mut rng = Rng::new(5);
    add(&store, &result_at(&mut rng, "aa", 10.0), "a.json", date(0), false).unwrap();
    let before = load(&store).unwrap();
    // Another scene under the same device, dataset and scenario.
    let mut other = result_at(&mut rng, "bb", 10.0);
    let r = &mut other.groups[0].results[1];
    r.scene.width = 64;
    r.scene_hash = r.scene.hash(&r.params);
    let e = add(&store, &other, "other.json", date(1), false).unwrap_err();
    let text = e.to_string();
    assert!(matches!(e, StoreError::Mismatch { .. }), "{text}");
    assert!(
        text.contains("other.json: llvmpipe (LLVM 15.0.6, 256 bits) (llvmpipe Mesa 22.3.6, driver 1, Vulkan 1.3.230) / phantom / plain-box: scene_hash is"),
        "{text}"
    );
    // Nothing was written, not even the entry of the scenario that matched.
    let after = load(&store).unwrap();
    assert_eq!(
        after.iter().map(|s| s.entries.len()).collect::<Vec<_>>(),
        before.iter().map(|s| s.entries.len()).collect::<Vec<_>>()
    );
    // Refused within one batch too: the first result's entries are not written either.
    let fine = result_at(&mut rng, "b2", 10.0);
    let batch = [("fine.json".to_string(), fine, date(1)), ("other.json".to_string(), other.clone(), date(1))];
    let e = add_all(&store, &batch, false).unwrap_err().to_string();
    assert!(e.starts_with("other.json: ") && e.contains("plain-box: scene_hash"), "{e}");
    assert_eq!(load(&store).unwrap()[0].entries.len(), 1);
    // And a result that disagrees with an earlier one of the same batch.
    let fresh = temp_dir("store-batch");
    let first = result_at(&mut rng, "b3", 10.0);
    let batch = [("first.json".to_string(), first, date(1)), ("other.json".to_string(), other.clone(), date(2))];
    let e = add_all(&fresh, &batch, false).unwrap_err().to_string();
    assert!(e.starts_with("other.json: ") && e.contains("plain-box: scene_hash"), "{e}");
    assert!(!fresh.exists(), "nothing written");
    // Another schema of the series (a pass more) is refused by name too.
    let mut passes = result_at(&mut rng, "cc", 10.0);
    passes.groups[0].results[0].passes.push("edit".into());
    let e = add(&store, &passes, "p.json", date(2), false).unwrap_err().to_string();
    assert!(e.contains("/ phantom / plain: passes is"), "{e}");
    let mut schema = result_at(&mut rng, "dd", 10.0);
    schema.schema = "loupe-bench/2".into();
    let e = add(&store, &schema, "s.json", date(3), false).unwrap_err().to_string();
    assert!(e.contains("/ phantom / plain: schema is \"loupe-bench/2\" in the result but \"loupe-bench/1\""), "{e}");
    // A result without a commit, and a folder that is not a store.
    let mut unknown = result_at(&mut rng, "unknown", 10.0);
    unknown.git_commit = "unknown".into();
    assert!(matches!(add(&store, &unknown, "u.json", date(4), false), Err(StoreError::NoCommit { .. })));
    let not_store = temp_dir("store-not");
    std::fs::create_dir_all(&not_store).unwrap();
    std::fs::write(not_store.join("x.txt"), "x").unwrap();
    let e = add(&not_store, &result_at(&mut rng, "ee", 1.0), "e.json", date(5), false).unwrap_err().to_string();
    assert!(e.contains("not a history store"), "{e}");
    assert!(load(&not_store).is_err());
    let _ = std::fs::remove_dir_all(&store);
    let _ = std::fs::remove_dir_all(&not_store);
    let _ = std::fs::remove_dir_all(&fresh);
}

#[test]
fn commit_dates_come_from_git_and_slugs_stay_apart() {
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    let head = crate::bench::git_commit();
    if head != "unknown" {
        let (unix, iso) = commit_date(here, &head).unwrap();
        assert!(unix > 1_600_000_000 && iso.contains('T'), "{unix} {iso}");
    }
    let e = commit_date(here, "0000000000000000000000000000000000000000").unwrap_err();
    assert!(!e.is_empty());
    assert_eq!(parse_date("1700000000"), Ok((1_700_000_000, "@1700000000".into())));
    assert!(parse_date("yesterday").is_err());
    assert_ne!(slug("a b"), slug("a-b"));
    assert!(slug("llvmpipe (LLVM 15.0.6)").starts_with("llvmpipe-llvm-15-0-6-"), "{}", slug("llvmpipe (LLVM 15.0.6)"));
}
