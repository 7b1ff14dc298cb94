#!/usr/bin/env bash
# The DESIGN §5 cross-backend cases on every GPU adapter and on the CPU engine, in one run, with
# a release binary built beforehand (this script builds nothing):
#
#   cargo build --release                       # on the build machine
#   benches/device.sh [path/to/tecpiv]          # here or on the GPU machine (default:
#                                               # target/release/tecpiv, then tecpiv on PATH)
#
# Prints the adapters, then one JSON line per case and engine: case, engine, adapter, frame
# size, vectors, seconds per pair (median of the repeats after a warm-up run, correlation and
# validation only: frames are read before the clock starts), vectors/s, host peak memory
# (VmHWM of that run's process, both frames included). Frames are rendered once by
# `tecpiv synth` into a temporary directory (DESIGN §5 shear zone: centred, half the frame wide,
# V_l = 0, V_r = 5 px, 0.028 particles/px², 8-bit) and removed after their case.
#
# Environment:
#   TECPIV_DEVICE_CASES   which cases, space-separated (default: all four below)
#   TECPIV_DEVICE_REPEATS timed runs per case (default 3)
#   TECPIV_DEVICE_SOFTWARE_MAX  largest frame (pixels) run on a software adapter such as
#                         lavapipe (default 1100000: only the 1024² case; lavapipe is 5–50×
#                         slower than the CPU engine and would take the whole budget)
#   TECPIV_DEVICE_BUDGET  seconds; cases that would start after it are skipped (default 280)
#   TECPIV_DEVICE_DIR     where frames go (default: a new directory under ${TMPDIR:-/tmp})
#
# On a machine without a Vulkan loader see DESIGN §1 (libvulkan1 from Debian, dpkg -x, ldconfig;
# VK_DRIVER_FILES for the NVIDIA ICD). WGPU_BACKEND=vulkan keeps wgpu off GL.
set -euo pipefail

bin="${1:-}"
if [[ -z "$bin" ]]; then
    here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
    if [[ -x "$here/target/release/tecpiv" ]]; then
        bin="$here/target/release/tecpiv"
    else
        bin="$(command -v tecpiv || true)"
    fi
fi
if [[ -z "$bin" || ! -x "$bin" ]]; then
    echo "device.sh: no tecpiv binary (build one with cargo build --release, or give its path)" >&2
    exit 2
fi

repeats="${TECPIV_DEVICE_REPEATS:-3}"
software_max="${TECPIV_DEVICE_SOFTWARE_MAX:-1100000}"
budget="${TECPIV_DEVICE_BUDGET:-280}"
cases="${TECPIV_DEVICE_CASES:-shear1024_w32 shear4000_w128_s32 shear8000_w128_s32 dslr8688x5792_passes128_64_32}"
if [[ -n "${TECPIV_DEVICE_DIR:-}" ]]; then
    dir="$TECPIV_DEVICE_DIR"
    mkdir -p "$dir"
else
    dir="$(mktemp -d "${TMPDIR:-/tmp}/tecpiv-device.XXXXXX")"
    trap 'rm -rf "$dir"' EXIT
fi
start=$SECONDS

# case name -> "WIDTHxHEIGHT" and the correlation arguments.
case_size() {
    case "$1" in
        shear1024_w32) echo 1024x1024 ;;
        shear4000_w128_s32) echo 4000x4000 ;;
        shear8000_w128_s32) echo 8000x8000 ;;
        dslr8688x5792_passes128_64_32) echo 8688x5792 ;;
        *) echo "device.sh: unknown case $1" >&2; exit 2 ;;
    esac
}
case_args() {
    case "$1" in
        shear1024_w32) echo "--window 32 --step 16" ;;
        shear4000_w128_s32 | shear8000_w128_s32) echo "--window 128 --step 32" ;;
        dslr8688x5792_passes128_64_32) echo "--passes 128,64,32 --overlap 50" ;;
    esac
}

echo "# tecpiv: $("$bin" --version) ($bin)"
echo "# host: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//')"
echo "# adapters:"
# Mesa's software driver complains on stderr when XDG_RUNTIME_DIR is unset; nothing else is hidden.
adapters="$("$bin" bench-case --list-adapters 2> >(grep -v XDG_RUNTIME_DIR >&2))"
if [[ -n "$adapters" ]]; then
    echo "$adapters" | sed 's/^/#   /'
else
    echo "#   (none)"
fi

for c in $cases; do
    size="$(case_size "$c")"
    w="${size%x*}"
    h="${size#*x}"
    pixels=$((w * h))
    if ((SECONDS - start > budget)); then
        echo "{\"case\": \"$c\", \"skipped\": \"time budget of ${budget} s spent\"}"
        continue
    fi
    frames="$dir/$c"
    if [[ ! -f "$frames/frame_0001.tif" ]]; then
        if ! "$bin" synth --flow shear --size "$size" --v-left 0 --v-right 5 --seed 2026 \
            -o "$frames" >"$dir/synth.log" 2>&1; then
            cat "$dir/synth.log" >&2
            exit 2
        fi
    fi
    a="$frames/frame_0000.tif"
    b="$frames/frame_0001.tif"
    read -r -a extra <<<"$(case_args "$c")"
    # The CPU engine first, then every adapter by name.
    "$bin" bench-case "$a" "$b" --case "$c" --backend cpu --repeats "$repeats" "${extra[@]}"
    while IFS= read -r line; do
        [[ -z "$line" ]] && continue
        name="$(sed -n 's/.*"adapter":"\([^"]*\)".*/\1/p' <<<"$line")"
        type="$(sed -n 's/.*"device_type":"\([^"]*\)".*/\1/p' <<<"$line")"
        if [[ "$type" == "Cpu" ]] && ((pixels > software_max)); then
            echo "{\"case\": \"$c\", \"adapter\": \"$name\", \"skipped\": \"software adapter, frame above TECPIV_DEVICE_SOFTWARE_MAX=$software_max px\"}"
            continue
        fi
        if ((SECONDS - start > budget)); then
            echo "{\"case\": \"$c\", \"adapter\": \"$name\", \"skipped\": \"time budget of ${budget} s spent\"}"
            continue
        fi
        "$bin" bench-case "$a" "$b" --case "$c" --backend gpu --adapter "$name" \
            --repeats "$repeats" "${extra[@]}" ||
            echo "{\"case\": \"$c\", \"adapter\": \"$name\", \"failed\": true}"
    done <<<"$adapters"
    rm -rf "$frames"
done
echo "# total $((SECONDS - start)) s"
