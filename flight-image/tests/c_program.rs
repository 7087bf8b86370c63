//! The C program of `c/` compiles against the committed header and the static library with the
//! system's `cc`, flies the recorded states of the paper's regulation through the C interface
//! and matches the commands the Rust simulator recorded (`fixtures/`, from `sms-sim run`).

use std::path::PathBuf;
use std::process::Command;

#[test]
fn c_program_flies_the_paper_regulation() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    // `cargo test` builds the rlib only: build the static library the C program links
    // (target/release/deps/c_program-HASH -> target/release/libflight_image.a).
    let build = Command::new(env!("CARGO"))
        .args(["build", "--release", "-q", "-p", "flight-image", "--lib"])
        .status()
        .expect("cargo build");
    assert!(build.success(), "cargo build -p flight-image --lib failed");
    let exe = std::env::current_exe().unwrap();
    let lib = exe
        .parent()
        .unwrap()
        .parent()
        .unwrap()
        .join("libflight_image.a");
    assert!(lib.exists(), "{} not built", lib.display());
    let out = std::env::temp_dir().join(format!("sms20_paper_regulation_{}", std::process::id()));
    let cc = Command::new("cc")
        .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-O2", "-I"])
        .arg(dir.join("include"))
        .arg(dir.join("c/paper_regulation.c"))
        .arg(&lib)
        .args(["-lm", "-lpthread", "-ldl", "-o"])
        .arg(&out)
        .output()
        .expect("cc");
    assert!(
        cc.status.success(),
        "cc: {}",
        String::from_utf8_lossy(&cc.stderr)
    );
    let run = Command::new(&out)
        .arg(dir.join("fixtures/paper_regulation_head.csv"))
        .output()
        .expect("run the C program");
    let _ = std::fs::remove_file(&out);
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(stdout.contains("100 steps"), "{stdout}");
}
