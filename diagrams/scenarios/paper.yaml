# The `paper` scenario (the default), fitted in two rounds by
#   python -m analysis.calibrate --target paper --start analysis/calibration/start-paper.yaml
#   python -m analysis.calibrate --target paper --start <round 1> --xtol 1e-4 --diff-step 0.05 --max-evaluations 25
# on 2026-12-14: least squares over noise-free simulated throws (round 1: 12 evaluations,
# xtol reached, e(c0) = +29.8 cm, slope -2.66 cm/ms; round 2: 25 evaluations, the limit).
# It matches the memo's learning: slope/J_hat = 0.309, so the eigenvalue of I - J_hat^-1 J
# is 0.69 (the memo's 0.69). See analysis/calibrate.py for the targets.
# Fitted: servo.kp = 15.33, truth.link_inertia = 0.03748 kg m^2, truth.motor_no_load_speed = 57.19 rad/s.
# Measured at the fit: e(c0) = +28.0 cm, slope -3.20 cm/ms over 137.9, 147.9 ms,
# model slope J_hat = -10.34 cm/ms there. Every other value is the default.
task: throw  # whose scenario this is: diagrams.throw's family
name: paper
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
  wind_y: 0.0
  yaw_inertia: 0.05
  yaw_torque_limit: 20.0
  yaw_encoder_offset: 0.0
  yaw_encoder_scale: 1.0
model:
  link_inertia: 0.02
  link_length: 0.164
  release_angle_deg: 135.0
servo:
  kp: 15.32914495762032
  kv: 1.0
  period: 0.001
  yaw_kp: 60.0
  yaw_kv: 3.0
  yaw_move_time: 0.3
  yaw_hold_time: 0.2
target:
  plate_x: 5.75
  height: -0.9
  commands: 1
  lateral: 0.0
simulation:
  # The throw's plant: Drake's MultibodyPlantConfig (applied by AddMultibodyPlant).
  plant:
    time_step: 5.0e-05
    use_sampled_output_ports: true
    penetration_allowance: 0.001
    stiction_tolerance: 0.0001
    contact_model: hydroelastic_with_fallback
    discrete_contact_approximation: lagged
    sap_near_rigid_threshold: 1.0
    contact_surface_representation: polygon
    adjacent_bodies_collision_filters: true
  # The fast path's flight: Drake's SimulatorConfig (applied by ApplySimulatorConfig). RK3
  # steps by its accuracy, at most 10 ms a step (at 0.1 s a step can cross the plate and back
  # unseen); diagrams/scenarios/sampled.yaml gives the sampled flight's 1 ms and 1e-6.
  flight:
    integration_scheme: runge_kutta3
    max_step_size: 0.01
    accuracy: 1.0e-03
    use_error_control: true
    start_time: 0.0
    target_realtime_rate: 0.0
    publish_every_time_step: false
  sample_period: 0.001
  settle_time: 0.05
  max_flight_time: 3.0
  # m = 2: the fast path steps the yaw's move and hold (the ball seated) at 0.5 ms, then the
  # swing at plant.time_step; the reference path steps it all at plant.time_step
  # (tests/test_yaw_arm.py: the phase moves a hit by at most 0.25 mm in the studies' cases).
  yaw_time_step: 5.0e-4
  path: fast
  # The flight's drag and plate sensors: continuous (the drag a Drake block the plant
  # evaluates at every step, the plate read at the contact itself: a witness function on the
  # fast path's flight, the monitor at every plant step on the reference path) or sampled
  # (held and sampled every sample_period: diagrams/scenarios/sampled.yaml; docs/numerics.md,
  # "The continuous flight, the default").
  flight_model: continuous
