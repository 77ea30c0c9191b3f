# The paper plant under a load step at the plant input, PID with a derivative filter of
# 0.03 s, minimising the IAE of the output under the five frequency-domain
# specifications (each on the exact delay; the smallest margin over the crossovers).
name: margins

plant: {gain: 1.0, time_constant: 1.0, delay: 0.3}

controller:
  type: pid
  derivative_filter: 0.03    # seconds

objective:
  criterion: iae
  scenario: disturbance
  horizon: 15.0              # seconds

constraints:
  min_phase_margin: 45                 # degrees
  min_gain_margin: 2.0                 # a ratio (6.02 dB)
  min_delay_margin: 0.1                # seconds of extra dead time the loop tolerates
  max_complementary_sensitivity: 1.3   # M_t = max |T(jw)|
  max_control_sensitivity: 10          # max |C(jw) S(jw)|: measurement noise to u

model:
  pade_order: auto
