# The default robot (paper.yaml) with the sampled flight model: the drag recomputed in a
# Python LeafSystem every sample_period (1 ms) and held between, the plate sampled at the
# same 1 kHz (the camera reads the last frame before the contact), and the flight's RK3 at
# 1e-6, at most 1 ms a step (the 1 kHz events cap it there anyway). It hits ≈ 0.7 mm below the continuous default (its 1 ms hold of the drag: 0.2–1 mm
# off the drag's ODE, where the continuous flight is within 2 µm). docs/numerics.md, "The
# continuous flight, the default"; tests/throw/test_continuous_flight.py compares the two.
task: throw  # whose scenario this is: diagrams.throw's family
name: sampled
simulation:
  flight_model: sampled
  flight:
    max_step_size: 0.001
    accuracy: 1.0e-06
