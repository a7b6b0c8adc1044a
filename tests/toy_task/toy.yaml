# The toy task's default: a launcher 10 % weaker than the model believes, in air with a linear
# drag of 0.05 /s, aiming at 2 m; the camera's σ is 1 mm.
task: toy
name: toy
truth:
  launch_gain: 0.9
  drag_rate: 0.05
  gravity: 9.81
  camera_noise_sigma: 0.001
model:
  gravity: 9.81
target:
  height: 2.0
