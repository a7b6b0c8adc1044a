# An example scenario: a robot whose camera reads the hit height without noise.
# A scenario file gives only what it changes; every field it leaves out keeps the value of
# the default scenario, diagrams/scenarios/paper.yaml, which lists every field with its
# units. Copy this file, change what you study, and pass it with --scenario FILE.yaml.
# Units are SI: kg, m, s, rad, N m; the allowed ranges are in docs/program.md ("Bad input").
task: throw  # whose scenario this is: diagrams.throw's family
name: example
truth:
  camera_noise_sigma: 0.0
