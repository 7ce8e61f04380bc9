#!/usr/bin/env bash
# Installs, without touching the system, what the processor-in-the-loop stage needs:
# Debian's rustc-web/cargo-web (a rustc with its own library source, for -Zbuild-std on
# thumbv7em-none-eabihf) and its clippy, its LLVM and lld (rust-lld), qemu-system-arm and
# arm-none-eabi binutils. Everything is fetched with `apt-get download` and unpacked with
# `dpkg -x` into $CORTEX_M_HOME (default ~/.cache/rinav/cortex-m); nothing is installed system-wide
# (installing qemu-system-arm would remove this machine's qemu-utils from backports).
#
# Package versions are found from the apt lists at run time, not hard-coded. The script is
# idempotent: if the unpacked set matches the packages apt resolves now, it does nothing.
# Prints the toolchain directory on its last line.
set -euo pipefail
HOME_DIR=${CORTEX_M_HOME:-${XDG_CACHE_HOME:-$HOME/.cache}/rinav/cortex-m}
mkdir -p "$HOME_DIR/debs" "$HOME_DIR/bin"

if [ -z "${CORTEX_M_SKIP_APT_UPDATE:-}" ]; then
  apt-get update -qq >/dev/null 2>&1 || echo "warning: apt-get update failed; using the existing lists" >&2
fi

# The version apt would install, and a field of that version's record.
candidate() { apt-cache policy "$1" 2>/dev/null | awk '$1=="Candidate:" {print $2; exit}'; }
field() {
  local v
  v=$(candidate "$1")
  [ -n "$v" ] && [ "$v" != "(none)" ] || return 0
  apt-cache show "$1=$v" 2>/dev/null | awk -v f="$2:" '$1==f {sub(/^[^:]*: /, ""); print; exit}'
}
installed() { dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q 'install ok installed'; }
# Direct dependencies of a package (first alternative of each, without version constraints).
depends() { field "$1" Depends | tr ',' '\n' | sed 's/|.*//; s/(.*)//; s/:any//; s/^ *//; s/ *$//' | grep -v '^$' || true; }

# The Rust toolchain: its standard library package carries the version in its name.
RUSTV=$(field libstd-rust-web-dev Depends | grep -o 'libstd-rust-web-[0-9.]*[0-9]' | head -1 | sed 's/libstd-rust-web-//')
[ -n "$RUSTV" ] || { echo "error: apt knows no rustc-web (is bookworm-security in the sources?)" >&2; exit 1; }
# rust-web-llvm depends on llvm-NN; rust-lld is lld-NN of the same LLVM.
LLVMV=$( (depends rust-web-llvm | grep -o '^llvm-[0-9]*' || true) | head -1 | sed 's/llvm-//')
[ -n "$LLVMV" ] || { echo "error: cannot tell which LLVM rust-web-llvm uses" >&2; exit 1; }
LLD=lld-$LLVMV
ROOTS="rustc-web cargo-web rust-web-clippy libstd-rust-web-$RUSTV libstd-rust-web-dev rust-web-src rust-web-llvm libllvm$LLVMV $LLD qemu-system-arm binutils-arm-none-eabi"

# The stamp records the root packages at the versions apt would install now: when it matches,
# the unpacked toolchain is current and nothing needs fetching.
WANT=$(for p in $ROOTS; do echo "$p=$(candidate "$p")"; done)
STAMP="$HOME_DIR/packages.txt"
if [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$WANT" ] && [ -x "$HOME_DIR/bin/deb-cargo" ]; then
  echo "cortex-m toolchain up to date (rustc-web $RUSTV, $LLD)" >&2
  echo "$HOME_DIR"
  exit 0
fi

# Closure over dependencies this machine lacks (the unpacked binaries need their shared libs).
declare -A SEEN=()
PKGS=()
visit() {
  local p=$1
  [ -n "${SEEN[$p]:-}" ] && return
  SEEN[$p]=1
  [ -n "$(field "$p" Version)" ] || return 0
  PKGS+=("$p")
  local d
  for d in $(depends "$p"); do
    # Not needed to run rustc, cargo, rust-lld or qemu-system-arm -M mps2-an386: the full
    # LLVM tool set, QEMU's firmware images, the C toolchain rustc-web lists for host links.
    case "$d" in llvm-[0-9]*|qemu-system-data|qemu-system-common|ipxe-qemu|seabios|gcc|libc-dev|binutils) continue ;; esac
    installed "$d" || visit "$d"
  done
}
for r in $ROOTS; do visit "$r"; done

echo "fetching ${#PKGS[@]} packages (rustc-web $RUSTV, $LLD, qemu-system-arm)" >&2
rm -rf "$HOME_DIR/root" "$HOME_DIR/debs"
mkdir -p "$HOME_DIR/root" "$HOME_DIR/debs"
(cd "$HOME_DIR/debs" && apt-get download "${PKGS[@]}" 2>&1 | grep -v 'unsandboxed' >&2 || true)
for deb in "$HOME_DIR"/debs/*.deb; do dpkg -x "$deb" "$HOME_DIR/root"; done
ROOT=$HOME_DIR/root
LIBS=$ROOT/usr/lib/x86_64-linux-gnu:$ROOT/lib/x86_64-linux-gnu
[ -x "$ROOT/usr/bin/rustc" ] && [ -x "$ROOT/usr/bin/qemu-system-arm" ] || { echo "error: unpacking failed" >&2; exit 1; }
[ -e "$ROOT/usr/bin/rust-lld" ] || ln -sf "$(ls "$ROOT"/usr/lib/llvm-*/bin/lld | head -1)" "$ROOT/usr/bin/rust-lld"

cat > "$HOME_DIR/bin/qemu-system-arm" <<WRAP
#!/bin/sh
LD_LIBRARY_PATH=$LIBS exec $ROOT/usr/bin/qemu-system-arm "\$@"
WRAP
cat > "$HOME_DIR/bin/deb-cargo" <<WRAP
#!/bin/sh
# Debian's cargo, rustc and clippy (own sysroot and core source, for -Zbuild-std), linking
# with rust-lld; its bin first on PATH, so that \`deb-cargo clippy\` finds Debian's cargo-clippy.
export PATH=$ROOT/usr/bin:\$PATH LD_LIBRARY_PATH=$LIBS RUSTC=$ROOT/usr/bin/rustc RUSTDOC=$ROOT/usr/bin/rustdoc RUSTC_BOOTSTRAP=1
export CARGO_TARGET_THUMBV7EM_NONE_EABIHF_LINKER=$ROOT/usr/bin/rust-lld
exec $ROOT/usr/bin/cargo "\$@"
WRAP
for tool in size nm objdump; do
  printf '#!/bin/sh\nexec %s "$@"\n' "$ROOT/usr/bin/arm-none-eabi-$tool" > "$HOME_DIR/bin/arm-none-eabi-$tool"
done
chmod +x "$HOME_DIR"/bin/*
"$HOME_DIR/bin/deb-cargo" --version >&2
"$HOME_DIR/bin/qemu-system-arm" --version | head -1 >&2
echo "$WANT" > "$STAMP"
echo "$HOME_DIR"
