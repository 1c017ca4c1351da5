#!/usr/bin/env bash
# The learning targets of the foundation and discrete-baseline issues, run as a user would.
# Long (about 2 hours on 2 cores): run it in the background; every run resumes if interrupted.
#   nohup scripts/learning_checks.sh checks > checks.log 2>&1 &
# then: python scripts/summarize_checks.py checks
set -euo pipefail
out=${1:-checks}
suite run --algo td3 --env InvertedPendulum-v5 --seed 0-2 --profile quick --steps 30000 --results "$out/ip"
suite run --algo td3 --env Hopper-v5 --seed 0-2 --profile quick --steps 100000 --results "$out/hopper"
for algo in dqn reinforce ac; do
  suite run --algo "$algo" --env CartPole-v1 --seed 0-2 --profile quick --results "$out/discrete"
  suite run --algo "$algo" --env CliffWalking-v1 --seed 0-2 --profile quick --results "$out/discrete"
done
