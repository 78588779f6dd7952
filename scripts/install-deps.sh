#!/usr/bin/env bash
# Installs what ten needs at run time and what its tests need, on Debian or Ubuntu:
#   libvulkan1 + mesa-vulkan-drivers  the Vulkan loader and lavapipe (software Vulkan), so ten runs
#                                     without a GPU; a machine with a GPU driver uses that instead
#   e2fsprogs                         chattr, which a test uses to make a directory read-only for root
# Nothing is pip-installed, into the system's Python or any other: neither ten nor `cargo test`
# needs Python (tests/convert.rs writes PyTorch- and Keras-named weights with the safetensors
# crate), so the script works whichever python3 comes first on PATH (Debian 12's refuses pip
# installs, PEP 668).
# Runs `apt-get update` only when something is missing, uses sudo only when not root, installs
# nothing when all is present, and says what it did. Debian 12 (bookworm) gets Mesa 25 from
# bookworm-backports: ten's kernels run 1.5-2x faster on it than on bookworm's Mesa 22
# (docs/performance.md); if backports cannot be reached, bookworm's own Mesa is installed.
# Other systems: any Vulkan driver works (install your GPU vendor's, or Mesa's lavapipe); on macOS
# wgpu uses Metal and nothing needs installing.
set -euo pipefail

if ! command -v apt-get >/dev/null 2>&1; then
  echo "install-deps: no apt-get here; install a Vulkan driver (e.g. Mesa's lavapipe) and libvulkan yourself" >&2
  exit 0
fi
SUDO=""
if [ "$(id -u)" != 0 ]; then
  command -v sudo >/dev/null 2>&1 || { echo "install-deps: not root and no sudo: run this as root" >&2; exit 1; }
  SUDO="sudo"
fi
. /etc/os-release 2>/dev/null || true

mesa_version() { dpkg-query -W -f='${Version}' mesa-vulkan-drivers 2>/dev/null || true; }
backports=""
[ "${ID:-}" = debian ] && [ "${VERSION_CODENAME:-}" = bookworm ] && backports=bookworm-backports

missing=()
ldconfig -p | grep -c "libvulkan.so.1" >/dev/null || missing+=(libvulkan1)  # -c reads all: -q under pipefail can SIGPIPE ldconfig
ls /usr/share/vulkan/icd.d/lvp_icd*.json >/dev/null 2>&1 || missing+=(mesa-vulkan-drivers)
if [ -n "$backports" ] && [[ " ${missing[*]-} " != *" mesa-vulkan-drivers "* ]]; then
  case "$(mesa_version)" in 2[5-9].*|[3-9][0-9].*) ;; *) missing+=(mesa-vulkan-drivers) ;; esac
fi
command -v chattr >/dev/null 2>&1 || missing+=(e2fsprogs)

if [ "${#missing[@]}" = 0 ]; then
  echo "install-deps: nothing to install (mesa-vulkan-drivers $(mesa_version))"
  exit 0
fi
# Mesa and the loader go together, from the same suite.
pkgs=(libvulkan1 mesa-vulkan-drivers)
[[ " ${missing[*]} " == *" e2fsprogs "* ]] && pkgs+=(e2fsprogs)
echo "install-deps: installing ${pkgs[*]}${backports:+ (Mesa from $backports)}"

if [ -n "$backports" ] && ! grep -rqs "$backports" /etc/apt/sources.list /etc/apt/sources.list.d/; then
  printf 'Types: deb\nURIs: http://deb.debian.org/debian\nSuites: %s\nComponents: main\nSigned-By: /usr/share/keyrings/debian-archive-keyring.gpg\n' "$backports" \
    | $SUDO tee /etc/apt/sources.list.d/ten-backports.sources >/dev/null
fi
$SUDO apt-get update -qq
export DEBIAN_FRONTEND=noninteractive
if [ -n "$backports" ] && $SUDO apt-get install -y -qq --no-install-recommends -t "$backports" "${pkgs[@]}"; then
  :
else
  [ -n "$backports" ] && echo "install-deps: Mesa from $backports not installed; using the distribution's" >&2
  $SUDO apt-get install -y -qq --no-install-recommends "${pkgs[@]}"
fi
echo "install-deps: installed mesa-vulkan-drivers $(mesa_version)"
