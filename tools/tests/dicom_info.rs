//! `loupe info` on a DICOM folder: the series' facts and window, patient
//! identity only with `--show-identity`, `--series` checked.

use std::path::PathBuf;
use std::process::Command;

fn info(args: &[&str]) -> (bool, String) {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../datasets/dicom/cranium");
    assert!(dir.is_dir(), "{} is missing (run datasets-scripts/fetch first)", dir.display());
    let out = Command::new(env!("CARGO_BIN_EXE_loupe")).arg("info").arg(&dir).args(args).output().expect("loupe");
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    println!("$ loupe info {} {}\n{text}", dir.display(), args.join(" "));
    (out.status.success(), text)
}

#[test]
fn info_hides_the_patient_unless_asked() {
    let (ok, hidden) = info(&[]);
    assert!(ok && hidden.contains("CT \"Cranium axial\"") && hidden.contains("1 left out"), "{hidden}");
    assert!(hidden.contains("suggested range [-221, 185]"), "{hidden}");
    for secret in ["LOUPE^TEST^IDENTITY", "LOUPE-ID-4711", "1901-02-03"] {
        assert!(!hidden.contains(secret), "{secret} printed without --show-identity");
    }
    let (ok, shown) = info(&["--show-identity", "--series", "1"]);
    assert!(ok, "{shown}");
    for secret in ["LOUPE^TEST^IDENTITY", "LOUPE-ID-4711", "1901-02-03"] {
        assert!(shown.contains(secret), "{secret} missing with --show-identity");
    }
    let (ok, e) = info(&["--series", "2"]);
    assert!(!ok && e.contains("series") && e.contains("1..=1"), "{e}");
}
