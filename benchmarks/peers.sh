#!/usr/bin/env bash
# helistate's Navigator beside fusion-nav and PX4 EKF2 on the same input shapes, alternating in
# one invocation (the machines are noisy: compare within a run). The peers are built by
# ../shared/bench/peers/peers.sh (its own copy of helistate's part follows an older API and is
# not used); helistate's part is crates/helistate-core/examples/peers_shape.rs.
#
#   benchmarks/peers.sh [ROUNDS]
set -eu
cd "$(dirname "$0")/.."
rounds=${1:-3}
peers=../shared/bench/peers
b="${PEER_BENCH_DIR:-/tmp/helistate-peer-bench}"
if [ -x "$peers/peers.sh" ]; then
  PEER_BENCH_DIR="$b" "$peers/peers.sh" . 0 >/dev/null 2>&1 || true
fi
cargo build -q --release -p helistate-core --example peers_shape
ours=target/release/examples/peers_shape
for _ in $(seq "$rounds"); do
  for mode in cascade delayed seed coupled; do "$ours" "$mode"; done
  [ -x "$b/target/fusion_nav_bench/release/fusion_nav_bench" ] && "$b/target/fusion_nav_bench/release/fusion_nav_bench"
  [ -x "$b/target/ekf2_bench/release/ekf2_bench" ] && "$b/target/ekf2_bench/release/ekf2_bench" 2>/dev/null | cut -c1-120
done
