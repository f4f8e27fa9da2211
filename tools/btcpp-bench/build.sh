#!/bin/sh
# Builds BehaviorTree.CPP 4.10 (-O3, static, no Groot/SQLite/ZeroMQ) and the bench program
# that `tines bench engine --btcpp` runs. Needs only g++; never part of the test command.
#
#   tools/btcpp-bench/build.sh BTCPP_SOURCE_DIR [OUT_DIR]   (OUT_DIR: target/btcpp)
set -eu
src=${1:?usage: build.sh BTCPP_SOURCE_DIR [OUT_DIR]}
here=$(cd "$(dirname "$0")" && pwd)
out=${2:-$here/../../target/btcpp}
mkdir -p "$out/obj"
flags="-O3 -DNDEBUG -std=c++17 -fPIC -I$src/include -I$src/3rdparty -I$src/3rdparty/minitrace -I$src/3rdparty/tinyxml2 -I$src/3rdparty/minicoro -I$src/3rdparty/flatbuffers -DBTCPP_LIBRARY_VERSION=\"4.10.0\""
sources=$(sed -n "/^list(APPEND BT_SOURCE\$/,/^    )/p" "$src/CMakeLists.txt" | grep -o "src/[^ ]*\.cpp")
sources="$sources src/shared_library_UNIX.cpp 3rdparty/tinyxml2/tinyxml2.cpp 3rdparty/minitrace/minitrace.cpp"
objs=""
for s in $sources; do
    o="$out/obj/$(echo "$s" | tr / _).o"
    if [ ! -f "$o" ] || [ "$src/$s" -nt "$o" ]; then
        echo "compiling $s"
        g++ $flags -c "$src/$s" -o "$o"
    fi
    objs="$objs $o"
done
g++ $flags "$here/bench.cpp" $objs -o "$out/btcpp-bench" -lpthread -ldl
echo "built $out/btcpp-bench"
