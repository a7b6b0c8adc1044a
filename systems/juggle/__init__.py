"""The juggle's LeafSystems: the paddle servo, the ball camera and the hit monitor."""
