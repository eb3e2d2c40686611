#!/usr/bin/env bash
# Generate, build and install the ROS 2 message package tf2_msgs (tf2_msgs/msg/TFMessage only) into a
# venv that holds the ROS 2 Jazzy PyPI wheels (ros-jazzy-rclpy[fastrtps], ros-jazzy-geometry-msgs):
# there is no ros-jazzy-tf2-msgs wheel.  The package is a minimal ament_cmake package
# (rosidl_generate_interfaces, DEPENDENCIES geometry_msgs) configured against the venv as its ROS prefix
# and installed into it: lib/libtf2_msgs__*.so, include/tf2_msgs, share/tf2_msgs, share/ament_index,
# lib/python3.X/site-packages/tf2_msgs.  Only the C type supports (fastrtps_c, introspection_c) and
# the Python bindings are built (what rclpy needs); TF2_MSGS_WITH_CPP=1 also builds the C++ ones.
#
# usage: build_tf2_msgs.sh VENV   (or: pomona ros build-tf2, for the running environment)
# Needs cmake >= 3.21, a C and C++ compiler, Python headers; network only to pip install the pinned
# build wheels in requirements.txt (beside this script) from the package index; pip honours
# PIP_CONSTRAINT (e.g. PIP_CONSTRAINT=constraints/ros.txt).  Does nothing if tf2_msgs already works.
# TFMessage.msg is the one-line definition of ros2/geometry2's tf2_msgs (BSD-3-Clause); 0.36 is Jazzy's
# geometry2 series. Issue 8: the nodes' /tf and /tf_static subscriptions need this type.
set -euo pipefail

me=build_tf2_msgs.sh
die() { echo "$me: error: $*" >&2; exit 1; }

[ $# -eq 1 ] || die "usage: $me VENV"
[ -x "$1/bin/python" ] || die "no venv at '$1' (missing $1/bin/python)"
VENV=$(cd "$1" && pwd -P)
PY=$VENV/bin/python
REQ=$(dirname "$(readlink -f "${BASH_SOURCE[0]}")")/requirements.txt

# A working tf2_msgs: the class imports and its C type support loads (what rclpy's publishers need).
check_py='
from tf2_msgs.msg import TFMessage
TFMessage.__class__.__import_type_support__()
assert TFMessage._TYPE_SUPPORT is not None
'
# What this build is made of: rebuilt when this script or its pins change.
[ -f "$REQ" ] || die "missing $REQ"
BUILD_ID=$(cat "${BASH_SOURCE[0]}" "$REQ" | sha256sum | cut -d' ' -f1)
ID_FILE=$VENV/share/tf2_msgs/pomona-build.sha256
if "$PY" -c "$check_py" >/dev/null 2>&1 && [ "$(cat "$ID_FILE" 2>/dev/null)" = "$BUILD_ID" ]; then
  echo "$me: tf2_msgs already installed in $VENV"
  exit 0
fi

"$PY" -c 'import rclpy, geometry_msgs.msg' >/dev/null 2>&1 \
  || die "$VENV lacks rclpy/geometry_msgs: install the pomona[ros] wheels first"
"$PY" -c 'import numpy, sysconfig, os, sys; sys.exit(not os.path.exists(os.path.join(sysconfig.get_paths()["include"], "Python.h")))' \
  >/dev/null 2>&1 || die "$PY lacks numpy or the Python C headers (Python.h)"
for tool in cmake cc c++; do
  command -v "$tool" >/dev/null || die "'$tool' not found (Debian: apt-get install cmake gcc g++)"
done

WORK=$(mktemp -d)  # honours TMPDIR
trap 'rm -rf "$WORK"' EXIT
LOG=$WORK/log
run() {  # run STEP CMD...: quiet; on failure the log's tail, and the whole log kept in the venv
  if ! "${@:2}" >>"$LOG" 2>&1; then
    tail -n 25 "$LOG" >&2
    cp "$LOG" "$VENV/tf2_msgs-build.log" 2>/dev/null && echo "$me: full log: $VENV/tf2_msgs-build.log" >&2
    die "$1 failed"
  fi
}

echo "$me: installing the build wheels of requirements.txt into $VENV"
run "pip install -r $REQ" "$PY" -m pip install --disable-pip-version-check -q -r "$REQ"

SRC=$WORK/tf2_msgs
mkdir -p "$SRC/msg"
cat >"$SRC/msg/TFMessage.msg" <<'EOF'
geometry_msgs/TransformStamped[] transforms
EOF
cat >"$SRC/package.xml" <<'EOF'
<?xml version="1.0"?>
<package format="3">
  <name>tf2_msgs</name>
  <version>0.36.0</version>
  <description>tf2_msgs/msg/TFMessage only, generated locally by Pomona's build_tf2_msgs.sh.</description>
  <maintainer email="pomona@example.org">Pomona (generated locally)</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>geometry_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>
  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
EOF
cat >"$SRC/CMakeLists.txt" <<'EOF'
cmake_minimum_required(VERSION 3.21)
project(tf2_msgs C CXX)
option(TF2_MSGS_WITH_CPP "also generate the C++ message and type support libraries" OFF)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)

# The wheels' exported *__rosidl_generator_py targets name the include dirs of the machine that
# built them (/opt/python/cp311-cp311/...), which CMake rejects as missing: drop missing ones.
get_directory_property(_imported IMPORTED_TARGETS)
foreach(_t IN LISTS _imported)
  get_target_property(_dirs ${_t} INTERFACE_INCLUDE_DIRECTORIES)
  if(_dirs)
    set(_kept "")
    foreach(_d IN LISTS _dirs)
      if(_d MATCHES "^\\$<" OR EXISTS "${_d}")
        list(APPEND _kept "${_d}")
      endif()
    endforeach()
    set_target_properties(${_t} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_kept}")
  endif()
endforeach()

if(NOT TF2_MSGS_WITH_CPP)
  # rclpy needs only the C type supports: unregister the C++ generators (rosidl_generator_cpp,
  # rosidl_typesupport_cpp, rosidl_typesupport_{fastrtps,introspection}_cpp).
  list(FILTER AMENT_EXTENSIONS_rosidl_generate_idl_interfaces EXCLUDE REGEX "_cpp:")
endif()

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TFMessage.msg"
  DEPENDENCIES geometry_msgs
)
ament_export_dependencies(rosidl_default_runtime)
ament_package()
EOF

case "${TF2_MSGS_WITH_CPP:-0}" in 1|ON|on|yes|true) with_cpp=ON ;; *) with_cpp=OFF ;; esac
echo "$me: building tf2_msgs (C++: $with_cpp)"
export AMENT_PREFIX_PATH=$VENV
run "cmake configure" cmake -S "$SRC" -B "$WORK/build" \
  -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=OFF -DTF2_MSGS_WITH_CPP=$with_cpp \
  -DCMAKE_PREFIX_PATH="$VENV" -DCMAKE_INSTALL_PREFIX="$VENV" \
  -DPython3_EXECUTABLE="$PY" -DPython3_FIND_VIRTUALENV=FIRST
run "cmake build" cmake --build "$WORK/build" -j "$(nproc 2>/dev/null || echo 2)"
run "cmake install" cmake --install "$WORK/build"
# Keep the list of installed files, for removal: xargs rm -f < VENV/share/tf2_msgs/install_manifest.txt
cp "$WORK/build/install_manifest.txt" "$VENV/share/tf2_msgs/install_manifest.txt"
echo "$BUILD_ID" >"$ID_FILE"

"$PY" -c "$check_py
from rclpy.serialization import serialize_message, deserialize_message
m = TFMessage(transforms=[__import__('geometry_msgs.msg').msg.TransformStamped(child_frame_id='a')])
assert deserialize_message(serialize_message(m), TFMessage) == m
" >>"$LOG" 2>&1 || { tail -n 25 "$LOG" >&2; die "tf2_msgs installed but does not import/serialise in $VENV"; }
echo "$me: tf2_msgs installed into $VENV"
