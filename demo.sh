#!/usr/bin/env bash
# The main job on a fresh machine: build omni-sitl, fly the paper's Table 3
# scenario headless on the embedded default vehicle, draw the paper's
# Figures 2-11, fly the closed-loop scenarios (take off and land, steps,
# attitude flips at a fixed position, a disturbance, a rotor failure) and
# plot them, start `omni-sitl run` and fly it over MAVLink with the
# ground-station scripts (a mission whose legs are flown at a 45-degree roll,
# then an offboard square; tlog, ULog, plots and a 3-D view in Rerun written),
# and analyse what the vehicle can do (with its force map).
# Output goes to ./out (or the folder given as $1).
set -euo pipefail
cd "$(dirname "$0")"
out=${1:-out}
mkdir -p "$out"
cargo build --release --bin omni-sitl
python=$(scripts/venv.sh)
bin=target/release/omni-sitl

echo "== the paper's open-loop simulation (Table 3) =="
"$bin" sim scenarios/paper-table3.toml --out "$out/paper-table3.csv"
"$python" gcs-scripts/plot_sim.py "$out/paper-table3.csv" \
  --scenario scenarios/paper-table3.toml --out "$out/paper-table3"

echo "== closed loop: what no common multirotor can do =="
for s in takeoff-land steps attitude-steps disturbance rotor-failure; do
  "$bin" sim "scenarios/$s.toml" --out "$out/$s.csv"
  "$python" gcs-scripts/plot_sim.py "$out/$s.csv" --scenario "scenarios/$s.toml" --out "$out/$s" >/dev/null
done

echo "== over MAVLink: omni-sitl run, flown by the ground-station scripts =="
port=24560
rm -f "$out/demo.ulg"
"$bin" run --speed 4 --no-default-links --link "udp://127.0.0.1:$port" --tlog "$out/demo.tlog" \
  --ulog "$out/demo.ulg" --duration 600 &
sitl=$!
trap 'kill $sitl 2>/dev/null || true' EXIT
echo "-- a mission (gcs-scripts/plans/demo.plan): legs flown at a 45-degree roll"
"$python" gcs-scripts/mission.py gcs-scripts/plans/demo.plan --connect "udpin:127.0.0.1:$port" --speed 4
echo "-- offboard: a square at a 45-degree roll, yawing round"
"$python" gcs-scripts/demo_flight.py --connect "udpin:127.0.0.1:$port" --speed 4 \
  --track "$out/demo_track.csv" --plot "$out/demo_track.png"
kill $sitl 2>/dev/null || true
wait $sitl 2>/dev/null || true
trap - EXIT
"$python" gcs-scripts/plot_tlog.py "$out/demo.tlog" --out "$out/demo-tlog"
echo "-- the flight in 3-D (Rerun): $out/demo.rrd (open it with: .venv/bin/rerun $out/demo.rrd)"
"$python" gcs-scripts/view.py "$out/demo.ulg" --save "$out/demo.rrd"

echo "== a campaign: the demo mission with any rotor failing at any time (200 runs, every core) =="
"$bin" campaign campaigns/demo-mission-rotor-failure.toml --out "$out/campaign" 2>/dev/null
"$python" gcs-scripts/plot_campaign.py "$out/campaign"

echo "== hover allocation of the default vehicle (body FRD, z down) =="
"$bin" alloc --wrench 0,0,-29.41995,0,0,0

echo "== what the vehicle can do =="
"$bin" analyze --plot "$out/force-sphere.png"
echo "done: figures in $out/<scenario>/, force map in $out/force-sphere.png, the MAVLink flight in $out/demo.ulg and $out/demo.rrd, the campaign in $out/campaign/"
