# An example scenario: every field, at its default value (the `paper` scenario). Copy it,
# change what you study, and pass it with --scenario FILE.yaml. Fields left out keep their
# defaults. Units are SI: kg, m, s, rad, N m.
name: example
truth:
  link_inertia: 0.0374806216535444
  torque_limit: 40.0
  motor_no_load_speed: 57.18923602858479
  ball_mass: 0.02
  grip_friction: 0.3
  grip_stiffness: 30000.0
  grip_dissipation: 2.0
  drag: true
  drag_coefficient: 0.47
  air_density: 1.2
  camera_noise_sigma: 0.01
model:
  link_inertia: 0.02
  link_length: 0.164
  release_angle_deg: 135.0
servo:
  kp: 15.32914495762032
  kv: 1.0
  period: 0.001
target:
  plate_x: 5.75
  height: -0.9
simulation:
  time_step: 5.0e-05
  contact_approximation: lagged
  sample_period: 0.001
  settle_time: 0.05
  max_flight_time: 3.0
