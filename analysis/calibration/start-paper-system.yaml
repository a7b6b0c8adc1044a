# A starting point for `python -m analysis.calibrate`, read off a coarse grid search over
# servo gains, true inertia and back-EMF (low-gain servo, underestimated inertia).
servo:
  kp: 20.0
  kv: 1.0
truth:
  link_inertia: 0.03
  motor_no_load_speed: 50.0
