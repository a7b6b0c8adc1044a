# The default robot (paper.yaml) with the continuous flight model: the drag a Drake block the
# plant evaluates at every step, the plate read at the contact itself (a witness function on
# the fast path's flight, the monitor at every plant step on the reference path), and a
# flight integrator that steps by its accuracy (RK3 at 1e-3, at most 10 ms a step: at 0.1 s
# a step can cross the plate and back unseen). docs/numerics.md, "Item 2 as an option";
# tests/throw/test_continuous_flight.py proves it against the reference and today's robot.
task: throw  # whose scenario this is: diagrams.throw's family
name: continuous
simulation:
  flight_model: continuous
  flight:
    max_step_size: 0.01
    accuracy: 0.001
