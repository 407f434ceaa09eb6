#!/usr/bin/env bash
# Installs the built library in cargo-c's layout:
#   PREFIX/lib/libdrystack.so.X.Y.Z (soname libdrystack.so.N, N the C ABI version) and its two links,
#   PREFIX/lib/libdrystack.a, PREFIX/include/drystack.h and drystack.hpp (C++17 RAII wrapper),
#   PREFIX/lib/pkgconfig/drystack.pc (the shared library) and drystack-static.pc (the
#   archive and everything it needs: `pkg-config --static --libs drystack-static`).
# The libraries are installed without their debug info, which cargo's release profile
# keeps and which is most of their size (docs/c-api.md); DRYSTACK_KEEP_DEBUG=1 keeps it.
# Usage: scripts/install.sh PREFIX [LIBDIR]   (LIBDIR: where cargo put the libraries,
# default target/release). `make install PREFIX=...` builds and calls it.
set -euo pipefail
cd "$(dirname "$0")/.."
prefix=${1:?usage: scripts/install.sh PREFIX [LIBDIR]}
libdir_in=${2:-target/release}
dest=${DESTDIR:-}
version=$(sed -n 's/^version = "\(.*\)"/\1/p' Cargo.toml | head -1)
# The soname's number is the C ABI version (DRYSTACK_ABI_VERSION), which
# changes only when the ABI breaks.
abi=$(sed -n 's/^pub const DRYSTACK_ABI_VERSION: u32 = \([0-9]*\);/\1/p' src/capi/guard.rs)
[ -n "$abi" ] || { echo "install: DRYSTACK_ABI_VERSION not found in src/capi/guard.rs" >&2; exit 1; }
for f in libdrystack.so libdrystack.a; do
    [ -f "$libdir_in/$f" ] || { echo "install: $libdir_in/$f not found (run cargo build --release first)" >&2; exit 1; }
done
lib="$dest$prefix/lib"
install -d "$lib/pkgconfig" "$dest$prefix/include"
install -m 0755 "$libdir_in/libdrystack.so" "$lib/libdrystack.so.$version"
ln -sf "libdrystack.so.$version" "$lib/libdrystack.so.$abi"
ln -sf "libdrystack.so.$abi" "$lib/libdrystack.so"
install -m 0644 "$libdir_in/libdrystack.a" "$lib/libdrystack.a"
if [ "${DRYSTACK_KEEP_DEBUG:-0}" != 1 ]; then
    command -v strip > /dev/null || { echo "install: strip not found (Debian package binutils)" >&2; exit 1; }
    # Debug sections only: the shared library keeps its dynamic symbols and
    # the archive its symbol table, which linking needs.
    strip --strip-debug "$lib/libdrystack.so.$version" "$lib/libdrystack.a"
fi
install -m 0644 include/drystack.h include/drystack.hpp "$dest$prefix/include/"
cat > "$lib/pkgconfig/drystack.pc" <<PC
prefix=$prefix
exec_prefix=\${prefix}
libdir=\${exec_prefix}/lib
includedir=\${prefix}/include

Name: drystack
Description: Learn and plan dry-stone walls from irregular rocks (C ABI)
Version: $version
Requires.private: bullet-float64
Libs: -L\${libdir} -ldrystack
Libs.private: -lstdc++ -lgcc_s -lutil -lrt -lpthread -lm -ldl -lc
Cflags: -I\${includedir}
PC
# pkg-config cannot turn -ldrystack into the archive when the shared library
# lies beside it (the linker prefers the .so), so a static link has its own
# module naming the archive itself.
cat > "$lib/pkgconfig/drystack-static.pc" <<PC
prefix=$prefix
exec_prefix=\${prefix}
libdir=\${exec_prefix}/lib
includedir=\${prefix}/include

Name: drystack-static
Description: Learn and plan dry-stone walls from irregular rocks (C ABI, static archive)
Version: $version
Requires: bullet-float64
Libs: \${libdir}/libdrystack.a -lstdc++ -lgcc_s -lutil -lrt -lpthread -lm -ldl -lc
Cflags: -I\${includedir}
PC
echo "installed drystack $version into $dest$prefix (lib, include, lib/pkgconfig/drystack.pc and drystack-static.pc)"
