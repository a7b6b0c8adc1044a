"""The throw's LeafSystems: the trajectory source, the PD + feedforward servo, the motor, the yaw
servo (m = 2), the release detector and the plate monitor."""
