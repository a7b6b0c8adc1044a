# The default juggling scenario: a tennis ball batted upward by a 0.30 m paddle.
# The model's errors, each of a size a real paddle robot has:
# - restitution: the model assumes 0.80; the ball's contact (stiffness 2e4 N/m, Hunt–Crossley
#   0.10 s/m) gives about 0.83 from a 0.5 m drop and less at the juggle's faster impacts
#   (measured by tests/test_juggle_robot.py; e falls with impact speed);
# - the tilt encoders read 1.5° and −1.0° off (the paddle stands that far from its command);
# - the stroke's feedforward believes in 2.5 kg of the true 3.0 kg, so the servo lags;
# - no drag in the model; the truth has a tennis ball's (Cd 0.55).
task: juggle  # whose scenario this is: diagrams.juggle's family
name: juggle
truth:
  ball_mass: 0.057
  ball_stiffness: 20000.0
  ball_dissipation: 0.10
  ball_friction: 0.6
  tilt_encoder_offset_x: 0.02618   # 1.5°
  tilt_encoder_offset_y: -0.01745  # -1.0°
  stroke_force_limit: 400.0
  tilt_torque_limit: 30.0
  drag: true
  drag_coefficient: 0.55
  air_density: 1.2
  camera_noise_sigma: 0.003
model:
  restitution: 0.80
  stroke_mass: 2.5
  tilt_inertia: 0.008
servo:
  # About 20 Hz on the 3.0 kg stroke (ω = 126 rad/s, ζ ≈ 0.7) and on the tilts (0.008 kg m²)
  stroke_kp: 47000.0
  stroke_kv: 530.0
  tilt_kp: 125.0
  tilt_kv: 1.4
planner:
  apex_height: 0.5
  impact_acceleration: -4.9
  return_time: 0.2
  tilt_lead: 0.05
  fit_window: 0.25
  min_stroke_time: 0.08
simulation:
  # An error-controlled integrator (not runge_kutta2: fixed-step, it gains energy in the 1 ms
  # contact); each number's range, and what a hit costs at its bound: JUGGLE_RANGES in
  # diagrams/juggle/scenario.py.
  integration_scheme: runge_kutta3
  accuracy: 1.0e-4
  max_step_size: 0.01
  stiction_tolerance: 0.01
  camera_rate: 60.0
  drag_period: 0.01
  drop_height: 0.7
  drop_x: 0.02
  drop_y: -0.01
  reach: 0.1
