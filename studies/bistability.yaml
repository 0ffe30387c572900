name: bistability
description: >
  Hysteresis of stick-slip: WOB stepped from 60 to 200 kN and back down in 5-kN
  steps, each run starting from the previous run's final state, at three target
  speeds and both regularizations of the bit-rock law (ε = 2 and 0.5 rad/s).
  Going up, the string stays on steady rotation until it loses stability; coming
  down, it stays on the stick-slip cycle below that, down to the fold of the
  cycle: the bottom of the bistable band is the WOB below which no disturbance
  leads to stick-slip.
base:
  # Near the jump and the fold a step grows or decays for hundreds of seconds: with 200-s
  # steps 146 of the 342 had not settled (43 %), and two bands were an artefact of it.
  simulation.duration_s: 800
  metrics.window_start_s: 400     # each step's transient from the previous state
grid:
  rock.eps_rad_s: [2.0, 0.5]
  top_drive.target_rpm: [60, 100, 140]
sweep:
  axis: rock.wob_kn
  values: {range: [60, 200, 5]}
  direction: up-down
  start: steady
outputs:
  timeseries: false
