//! The Cortex-M toolchain (scripts/install-cortex-m-toolchain.sh: Debian's rustc with its
//! core source, rust-lld, arm-none-eabi binutils, qemu-system-arm) and what the PIL and HIL
//! stages do with it: build an image crate of `firmware/`, measure its sections.

use std::path::{Path, PathBuf};
use std::process::Command;

/// Why a Cortex-M stage (PIL, HIL) could not run.
#[derive(Debug)]
pub struct CortexMError(pub String);

impl std::fmt::Display for CortexMError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for CortexMError {}

pub(crate) fn err(message: impl Into<String>) -> CortexMError {
    CortexMError(message.into())
}

/// Where things are.
#[derive(Clone, Debug)]
pub struct CortexM {
    /// Repository root (holds `firmware/`).
    pub repo: PathBuf,
    /// Toolchain folder made by `scripts/install-cortex-m-toolchain.sh`.
    pub toolchain: PathBuf,
    /// Build folder; each image crate builds in a folder of its own under it.
    pub target_dir: PathBuf,
}

impl CortexM {
    /// The repository this binary was built from and the toolchain in `CORTEX_M_HOME` (or
    /// the installer's default).
    pub fn default_for_repo() -> Self {
        let repo = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
        let toolchain = std::env::var_os("CORTEX_M_HOME").map(PathBuf::from).unwrap_or_else(|| {
            let cache = std::env::var_os("XDG_CACHE_HOME").map(PathBuf::from).unwrap_or_else(|| {
                PathBuf::from(std::env::var_os("HOME").unwrap_or_default()).join(".cache")
            });
            cache.join("rinav/cortex-m")
        });
        let target_dir = repo.join("target");
        CortexM { repo, toolchain, target_dir }
    }

    /// A program of the toolchain.
    pub(crate) fn tool(&self, name: &str) -> Result<PathBuf, CortexMError> {
        let path = self.toolchain.join("bin").join(name);
        if path.exists() {
            Ok(path)
        } else {
            Err(err(format!(
                "{} not found: install the Cortex-M toolchain with scripts/install-cortex-m-toolchain.sh \
                 (or set CORTEX_M_HOME)",
                path.display()
            )))
        }
    }

    /// Builds the image crate `firmware/<name>` (release) with `features` and `env`, in
    /// `target_dir/<folder>`; returns the folder of the binaries, or the build's stderr.
    pub(crate) fn build(
        &self,
        name: &str,
        folder: &str,
        features: &str,
        env: &[(&str, &Path)],
    ) -> Result<PathBuf, String> {
        let cargo = self.tool("deb-cargo").map_err(|e| e.0)?;
        let target_dir = self.target_dir.join(folder);
        let mut command = Command::new(cargo);
        command
            .args(["build", "--release", "--quiet", "--features", features])
            .current_dir(self.repo.join("firmware").join(name))
            .env("CARGO_TARGET_DIR", &target_dir);
        for (key, value) in env {
            command.env(key, value);
        }
        let output = command.output().map_err(|e| format!("cannot run the Cortex-M cargo: {e}"))?;
        if !output.status.success() {
            return Err(String::from_utf8_lossy(&output.stderr).into_owned());
        }
        Ok(target_dir.join("thumbv7em-none-eabihf/release"))
    }
}

/// (flash, RAM without the stack) of an image from `arm-none-eabi-size -A`: flash is the
/// vector table, code, read-only data and the initial values of .data; RAM is .data, .bss and
/// .uninit.
pub(crate) fn sizes(setup: &CortexM, elf: &Path) -> Result<(u64, u64), CortexMError> {
    let out = Command::new(setup.tool("arm-none-eabi-size")?)
        .arg("-A")
        .arg(elf)
        .output()
        .map_err(|e| err(format!("cannot run arm-none-eabi-size: {e}")))?;
    let text = String::from_utf8_lossy(&out.stdout);
    let size_of = |name: &str| {
        text.lines()
            .find_map(|l| {
                let mut w = l.split_whitespace();
                (w.next() == Some(name)).then(|| w.next().and_then(|s| s.parse::<u64>().ok())).flatten()
            })
            .unwrap_or(0)
    };
    let flash = size_of(".vector_table") + size_of(".text") + size_of(".rodata") + size_of(".data");
    let ram = size_of(".data") + size_of(".bss") + size_of(".uninit");
    Ok((flash, ram))
}
