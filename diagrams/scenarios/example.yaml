# An example scenario: every field, at its default value. Copy it, change what you study,
# and pass it with --scenario FILE.yaml. Fields left out keep their defaults.
name: example
truth:               # the simulated robot
  link_inertia: 0.020        # link + rotor about the joint [kg m^2]
  torque_limit: 40.0         # motor stall torque, its saturation [N m]
  motor_no_load_speed: .inf  # back-EMF: no torque left at this speed [rad/s]
  ball_mass: 0.020           # [kg]
  grip_friction: 0.3         # ball-rim Coulomb friction
  grip_stiffness: 3.0e4      # ball-rim point-contact stiffness [N/m]
  grip_dissipation: 2.0      # ball-rim Hunt-Crossley dissipation [s/m]
  drag: true
  drag_coefficient: 0.47
  air_density: 1.2           # [kg/m^3]
  camera_noise_sigma: 0.01   # [m]
model:               # the model's beliefs
  link_inertia: 0.020        # I-hat of Eq. 5 [kg m^2]
  link_length: 0.164         # [m]
  release_angle_deg: 135.0
servo:
  kp: 180.0                  # [N m/rad]
  kv: 3.8                    # [N m s/rad]
  period: 0.001              # [s]
target:
  plate_x: 5.75              # [m]
  height: -0.9               # [m], relative to the shoulder
simulation:
  time_step: 5.0e-5          # [s]
  contact_approximation: lagged
  sample_period: 0.001       # [s]
  settle_time: 0.05          # [s]
  max_flight_time: 3.0       # [s]
