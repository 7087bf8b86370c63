//! The committed C header is what cbindgen generates from `src/lib.rs` today. Regenerate it
//! with `cbindgen --config cbindgen.toml --output include/sms20.h` (in `flight-image/`); the
//! test is skipped with a message when cbindgen is not installed (`.ci/run` installs it).

use std::path::PathBuf;
use std::process::Command;

#[test]
fn header_has_not_drifted() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let fresh = std::env::temp_dir().join(format!("sms20_{}.h", std::process::id()));
    let run = Command::new("cbindgen")
        .current_dir(&dir)
        .args(["--quiet", "--config", "cbindgen.toml", "--output"])
        .arg(&fresh)
        .status();
    let Ok(status) = run else {
        if std::env::var_os("CI").is_some() {
            panic!("cbindgen is not installed (cargo install cbindgen --version =0.29.2)");
        }
        eprintln!("cbindgen not installed: header drift not checked");
        return;
    };
    assert!(status.success(), "cbindgen failed");
    let fresh_text = std::fs::read_to_string(&fresh).unwrap();
    let _ = std::fs::remove_file(&fresh);
    let committed = std::fs::read_to_string(dir.join("include/sms20.h")).unwrap();
    assert!(
        fresh_text == committed,
        "include/sms20.h is not what cbindgen generates from src/lib.rs: regenerate it"
    );
}
