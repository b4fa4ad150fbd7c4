#!/usr/bin/env bash
# Build one ament_cmake interface package (rosidl_generate_interfaces) with plain cmake and
# install it into a venv prefix that holds the ROS pip wheels (../shared/docs/ros2-on-pip.md).
# Used by the Makefile for grasp_interfaces and for the compat stand-ins (compat/*).
#   usage: build_into_venv.sh SOURCE_DIR BUILD_DIR VENV_DIR
# Logs stay in BUILD_DIR (cmake.log, make.log); on failure their tail is printed.
set -euo pipefail
src=$(cd "$1" && pwd)
build=$2
venv=$(cd "$3" && pwd)
export AMENT_PREFIX_PATH="$venv" PATH="$venv/bin:$PATH"
command -v cmake >/dev/null || "$venv/bin/python" -m pip --disable-pip-version-check -q install cmake
mkdir -p "$build"
cd "$build"
cmake "$src" -DCMAKE_PREFIX_PATH="$venv" -DCMAKE_INSTALL_PREFIX="$venv" \
  -DPython3_EXECUTABLE="$venv/bin/python" -DBUILD_TESTING=OFF > cmake.log 2>&1 \
  || { tail -n 30 cmake.log; exit 1; }
cmake --build . --target install -j 2 > make.log 2>&1 || { tail -n 30 make.log; exit 1; }
