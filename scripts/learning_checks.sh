#!/usr/bin/env bash
# The learning checks of the foundation, discrete-baseline and method issues, run as a user would.
# Long (about 6 core-hours): run the two halves on two cores in the background; every run resumes
# from its checkpoint if interrupted, and a finished run is not redone.
#   nohup scripts/learning_checks.sh results/checks a > checks-a.log 2>&1 &
#   nohup scripts/learning_checks.sh results/checks b > checks-b.log 2>&1 &
# then: python scripts/summarize_checks.py results/checks
set -euo pipefail
out=${1:-results/checks}
part=${2:-all}
run() { suite run --profile quick "$@"; }
if [[ $part == a || $part == all ]]; then
  for algo in td3 amtd; do
    run --algo "$algo" --env InvertedPendulum-v5 --seed 0-2 --steps 30000 --results "$out/ip"
  done
  run --algo td3 --env Hopper-v5 --seed 0 --steps 100000 --results "$out/hopper"
  run --algo amtd --env Hopper-v5 --seed 0 --steps 100000 --results "$out/hopper"
  run --algo amtd --env Hopper-v5 --seed 1 --steps 100000 --results "$out/hopper"
fi
if [[ $part == b || $part == all ]]; then
  for algo in dqn reinforce ac active-ac; do
    run --algo "$algo" --env CartPole-v1 --seed 0-2 --results "$out/discrete"
  done
  for algo in ac active-ac dqn reinforce; do
    run --algo "$algo" --env CliffWalking-v1 --seed 0-2 --results "$out/discrete"
  done
  run --algo td3 --env Hopper-v5 --seed 2 --steps 100000 --results "$out/hopper"
  run --algo amtd --env Hopper-v5 --seed 2 --steps 100000 --results "$out/hopper"
  run --algo td3 --env Hopper-v5 --seed 1 --steps 100000 --results "$out/hopper"
fi
