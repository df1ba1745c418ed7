//! Embeds what a log's metadata records about the build: the git commit of
//! the source tree (`CAPSTEP_GIT_COMMIT`, "unknown" outside a git checkout)
//! and the rapier3d dependency lines of the workspace and simulator manifests
//! (`CAPSTEP_RAPIER`), which carry its version and feature set.

use std::path::Path;
use std::process::Command;

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let git = |args: &[&str]| {
        Command::new("git")
            .args(args)
            .current_dir(&root)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_owned())
    };
    let commit = git(&["rev-parse", "HEAD"]).unwrap_or_else(|| "unknown".to_owned());
    println!("cargo:rustc-env=CAPSTEP_GIT_COMMIT={commit}");
    let mut rapier = Vec::new();
    for manifest in ["Cargo.toml", "simulator/Cargo.toml"] {
        let path = root.join(manifest);
        println!("cargo:rerun-if-changed={}", path.display());
        if let Ok(text) = std::fs::read_to_string(&path) {
            for line in text
                .lines()
                .filter(|l| l.trim_start().starts_with("rapier3d"))
            {
                rapier.push(format!("{manifest}: {}", line.trim()));
            }
        }
    }
    let rapier = if rapier.is_empty() {
        "unknown".to_owned()
    } else {
        rapier.join("; ")
    };
    println!("cargo:rustc-env=CAPSTEP_RAPIER={rapier}");
    // A new commit moves HEAD's reflog: re-embed the commit.
    for f in [".git/HEAD", ".git/logs/HEAD"] {
        let p = root.join(f);
        if p.exists() {
            println!("cargo:rerun-if-changed={}", p.display());
        }
    }
    println!("cargo:rerun-if-changed=build.rs");
}
