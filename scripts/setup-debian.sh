#!/usr/bin/env bash
# Installs what asnde-audit needs to build and test on Debian 12, with apt-get,
# when it is missing. Safe to run again: installed packages are left alone.
# With --with-latex it also installs pdflatex, booktabs and PGFPlots (texlive,
# about 400 MB), which the report_latex_compiles test uses to compile the
# report's LaTeX; without them that test is skipped.
set -euo pipefail

packages=(
  build-essential cmake pkg-config git
  libeigen3-dev coinor-libipopt-dev libnlopt-dev libnlopt-cxx-dev
  libcli11-dev nlohmann-json3-dev libsleef-dev libgmp-dev
  libgtest-dev libgmock-dev libbenchmark-dev libmpfr-dev
  libopenmpi-dev openmpi-bin libcairo2-dev libonnx-dev libprotobuf-dev
  python3 python3-numpy python3-scipy python3-torch
  python3-dev pybind11-dev python3-pybind11 python3-pytest python3-venv python3-pip python3-setuptools python3-wheel
)
if [[ ${1:-} == --with-latex ]]; then
  packages+=(texlive-latex-base texlive-latex-recommended texlive-pictures)
fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [[ ${#missing[@]} -eq 0 ]]; then
  echo "setup-debian: all ${#packages[@]} packages present"
  exit 0
fi

sudo=""
if [[ $(id -u) -ne 0 ]]; then
  command -v sudo >/dev/null || { echo "setup-debian: run as root or install sudo" >&2; exit 1; }
  sudo="sudo"
fi
echo "setup-debian: installing ${missing[*]}"
$sudo apt-get update
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y --no-install-recommends "${missing[@]}"
