"""The throw's systems: the trajectory source, the PD + feedforward servo, the motor and the yaw
servo (m = 2), each of Drake's blocks; the release detector and the plate monitor, LeafSystems."""
