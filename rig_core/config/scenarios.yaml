# Scenarios of the paper. Each sets defaults over rig.yaml (`set`, dotted keys);
# --params files and --set override them. `window_s` is where the metrics are taken.
# `paper` holds what the paper reports for it (claims and Table 2's experimental VRF);
# `reference` the model spec's numbers from an independent event-driven integrator.

fig3:
  title: "Fig. 3: open-loop stick-slip, T_t = 39.57 N m, W_b = 1.79 kN"
  window_s: [30.0, 60.0]
  set:
    run.duration_s: 60.0
    controller.on_intervals_s: []
  paper:
    claim: "stick-slip of almost constant amplitude at T_t = 39.57 N m"
  reference: {amplitude_rad_s: 5.080, mean_bit_velocity_rad_s: 2.094, stuck_fraction: 0.267,
              stick_slip_period_s: 1.98}

fig4a:
  title: "Fig. 4a: SMC on at 30 s, ideal actuator, (w_d, lambda) = (3.1, 0.8)"
  window_s: [55.0, 60.0]
  set: &ideal
    run.duration_s: 60.0
    actuator.delay_s: 0.0
    actuator.min_torque_nm: null
    controller.on_intervals_s: [[30.0, .inf]]
    controller.omega_d: 3.1
    controller.lambda: 0.8
  paper:
    claim: "the controller leads the bit to w_d (fixed point, no vibration)"
  reference: {final_motor_torque_nm: 50.45}

fig4b:
  title: "Fig. 4b: SMC on at 30 s, ideal actuator, (w_d, lambda) = (5, 1)"
  window_s: [55.0, 60.0]
  set:
    <<: *ideal
    controller.omega_d: 5.0
    controller.lambda: 1.0
  paper:
    claim: "the controller leads the bit to w_d (fixed point, no vibration)"
  reference: {final_motor_torque_nm: 73.37}

fig8a:
  title: "Fig. 8a: SMC on at 30 s, 0.4 s delay and 22.62 N m floor, (w_d, lambda) = (3.1, 0.8)"
  window_s: [45.0, 60.0]
  set: &delayed
    run.duration_s: 60.0
    actuator.delay_s: 0.40
    actuator.min_torque_nm: 22.62
    controller.on_intervals_s: [[30.0, .inf]]
    controller.omega_d: 3.1
    controller.lambda: 0.8
  paper:
    claim: "no stick; a limit cycle around w_d, as in the experiment (Fig. 7)"
  reference: {stuck_fraction: 0.0, vrf_percent: 58.0}

fig8b:
  title: "Fig. 8b: SMC on at 30 s, 0.4 s delay and 22.62 N m floor, (w_d, lambda) = (5, 1)"
  window_s: [45.0, 60.0]
  set:
    <<: *delayed
    controller.omega_d: 5.0
    controller.lambda: 1.0
  paper:
    claim: "no stick; a limit cycle around w_d, as in the experiment (Fig. 7)"
  reference: {stuck_fraction: 0.0, vrf_percent: 52.9}

fig9:
  title: "Fig. 9: SMC on in [30.6, 60.6] s and [110.45, 150.4] s, delayed actuator"
  window_s: [170.0, 200.0]
  set:
    <<: *delayed
    run.duration_s: 200.0
    controller.on_intervals_s: [[30.6, 60.6], [110.45, 150.4]]
  paper:
    claim: "no stick while on; stick-slip returns after each switch-off"
  reference: {stuck_fraction: 0.27}

# Table 2: the controller settings of the six experiments, delayed actuator, SMC on
# at 30 s. The table's first row is labelled c_t^ but holds c_d^ (model spec, Sec. 5).
table2-a:
  title: "Table 2 (a): w_d 5, lambda 0.4, c_t^ 2.91, J_t^ 6.356"
  window_s: [60.0, 90.0]
  set: &table2
    <<: *delayed
    run.duration_s: 90.0
    controller.omega_d: 5.0
    controller.lambda: 0.4
    controller.delta1: 0.01
    controller.delta2: 1.0e-5
    controller.kappa: 1.0
    controller.c_d_hat: 0.0051
    controller.eps_cd: 0.00255
    controller.k_d_hat: 10.0
    controller.eps_kd: 5.0
    controller.c_t_hat: 2.91
    controller.eps_ct: 1.45
    controller.J_t_hat: 6.356
    controller.eps_Jt: 3.2
  paper: {vrf_percent: 47.86}

table2-b:
  title: "Table 2 (b): w_d 3.1, lambda 0.4, c_t^ 2.91, J_t^ 6.356"
  window_s: [60.0, 90.0]
  set:
    <<: *table2
    controller.omega_d: 3.1
    controller.lambda: 0.4
  paper: {vrf_percent: 59.26}

table2-c:
  title: "Table 2 (c): w_d 3.1, lambda 0.8, c_t^ 10.45, eps_ct 3"
  window_s: [60.0, 90.0]
  set:
    <<: *table2
    controller.omega_d: 3.1
    controller.lambda: 0.8
    controller.c_t_hat: 10.45
    controller.eps_ct: 3.0
    controller.J_t_hat: 13.92
    controller.eps_Jt: 2.0
  paper: {vrf_percent: 51.52}

table2-d:
  title: "Table 2 (d): w_d 3.1, lambda 0.4, c_t^ 10.45, eps_ct 2"
  window_s: [60.0, 90.0]
  set:
    <<: *table2
    controller.omega_d: 3.1
    controller.lambda: 0.4
    controller.c_t_hat: 10.45
    controller.eps_ct: 2.0
    controller.J_t_hat: 13.92
    controller.eps_Jt: 2.0
  paper: {vrf_percent: 57.58}

table2-e:
  title: "Table 2 (e): w_d 5, lambda 1, c_t^ 10.45, eps_ct 3"
  window_s: [60.0, 90.0]
  set:
    <<: *table2
    controller.omega_d: 5.0
    controller.lambda: 1.0
    controller.c_t_hat: 10.45
    controller.eps_ct: 3.0
    controller.J_t_hat: 13.92
    controller.eps_Jt: 2.0
  paper: {vrf_percent: 66.72}

table2-f:
  title: "Table 2 (f): w_d 5, lambda 1, c_t^ 10.45, eps_ct 2"
  window_s: [60.0, 90.0]
  set:
    <<: *table2
    controller.omega_d: 5.0
    controller.lambda: 1.0
    controller.c_t_hat: 10.45
    controller.eps_ct: 2.0
    controller.J_t_hat: 13.92
    controller.eps_Jt: 2.0
  paper: {vrf_percent: 64.72}
