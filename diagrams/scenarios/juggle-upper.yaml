# The juggle with each of the model's errors at the upper end of what a
# real paddle robot has ("an assumed restitution a few tenths off, a tilt encoder offset of a degree
# or two, servo lag, no drag in the model"). Everything not given here is juggle.yaml's.
# - restitution two tenths off: the model still assumes 0.80, the ball's Hunt–Crossley
#   dissipation is 0.25 s/m (juggle.yaml: 0.10), so the robot gives e = 0.68, 0.63, 0.60 at
#   impacts of 2.5, 3.1, 3.5 m/s on the paddle (measured as analysis.juggle_stability measures
#   e; 0.83, 0.80, 0.78 at 0.10 s/m). A real robot has it: a tennis ball loses its pressure
#   and its bounce with use (a new ball: e ≈ 0.73–0.76 on concrete), and the restitution was
#   measured once, with a new ball;
# - the tilt encoders read 2.0° and −2.0° off (juggle.yaml: 1.5°, −1.0°): an encoder zeroed
#   against the paddle's level by eye, or through a coupling that has slipped, is a degree or
#   two off;
# - servo lag as juggle.yaml's: the stroke's feedforward believes in 2.5 of the true 3.0 kg;
# - no drag in the model, as juggle.yaml's; the truth has a tennis ball's (Cd 0.55);
# - the camera as juggle.yaml's: σ = 3 mm a coordinate a frame.
# Measured before this file was written (3 seeds, 200 hits, no learning): a 2.0° tilt alone
# loses the ball within 3–4 hits (1.75°: 200, 200, 4 hits; 1.5°, juggle.yaml: never in 1000);
# a restitution error alone (0.20 s/m, or an assumed 0.95) does not.
task: juggle  # whose scenario this is: diagrams.juggle's family
name: juggle-upper
truth:
  ball_dissipation: 0.25
  tilt_encoder_offset_x: 0.03491   # 2.0°
  tilt_encoder_offset_y: -0.03491  # -2.0°
