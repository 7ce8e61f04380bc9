#!/usr/bin/env bash
# Builds Stage 4.1.1 and the reference program into tools/stage-reference/build/, and lays
# out the seed world there. A development tool: nothing a user runs or CI runs needs it.
#
#   STAGE_SRC=/path/to/Stage tools/stage-reference/build.sh   # an existing checkout of v4.1.1
#   tools/stage-reference/build.sh                            # clones github.com/rtv/Stage
#
# Needs cmake, g++ and Stage's libraries (Debian: cmake g++ libfltk1.3-dev libgl1-mesa-dev
# libglu1-mesa-dev libltdl-dev libpng-dev libjpeg-dev). About 2 minutes on 2 cores.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
build="$here/build"
mkdir -p "$build"
src="${STAGE_SRC:-$build/Stage}"
if [ ! -d "$src" ]; then
    git clone --branch v4.1.1 --depth 1 https://github.com/rtv/Stage "$src"
fi
# Stage 4.1.1 predates C++11; GCC 12 builds it in C++98 mode with -fpermissive.
cmake -S "$src" -B "$build/stage-build" -DCMAKE_BUILD_TYPE=Release \
    -DCMAKE_CXX_FLAGS="-std=c++98 -fpermissive -w" -DCMAKE_INSTALL_PREFIX="$build/stage" >/dev/null
cmake --build "$build/stage-build" -j2 --target install >/dev/null
lib="$(dirname "$(find "$build/stage" -name 'libstage.so' | head -n1)")"
g++ -O2 -std=c++98 -fpermissive -w -I"$build/stage/include" -o "$build/stage-reference" \
    "$here/stage_reference.cc" -L"$lib" -lstage -Wl,-rpath,"$lib"
# The seed layout: the world file finds its floorplan at ../train_map.png.
rm -rf "$build/world"
cp -r "$here/world" "$build/world"
cp "$repo/maps/seed/train_map.png" "$build/world/train_map.png"
echo "built $build/stage-reference; world $build/world/stage/train_env.world"
