# The price of sampling on the paper's plant e^(-0.3 s)/(s + 1): the ITAE-optimal PID
# (setpoint step, no overshoot) of the controller as deployed, sampled every Ts, for Ts/theta
# from 1/30 to 2/3. Each point is tuned and verified on the exact hybrid loop (the output
# between samples too); the study table's ITAE against Ts shows what a slower scan costs
# (the continuous optimum: ITAE 0.1121).
#
#   optune study configs/study_sample_time.yaml        # -> out/study_sample_time/
name: study_sample_time

plant: {gain: 1.0, time_constant: 1.0, delay: 0.3}

controller:
  type: pid
  derivative_filter: 0.01          # seconds, as in the paper
  sample_time: 0.05                # set by the sweep
  discretisation: backward

objective:
  criterion: itae
  scenario: setpoint
  horizon: 10.0

constraints:
  max_overshoot_pct: 0.0

baselines: [simc-pid, amigo]

study:
  sweep:
    - {field: controller.sample_time, values: [0.01, 0.02, 0.05, 0.1, 0.2]}
  workers: null
  executor: processes
  baselines: true
  polish: true
