# The default robot (paper.yaml) on the reference path: one diagram stepped at 50 µs
# through the whole throw, as every throw was simulated before the fast path. Use it to
# check a result against the fast path: python -m diagrams.throw --scenario reference
task: throw  # whose scenario this is: diagrams.throw's family
name: reference
simulation:
  path: reference
