"""The task models Ŝ the robot believes in, and what they share: free of Drake (numpy only).

The throw's ballistics (``ballistic_model``: Ŝ, Ŝ⁻¹ and Ĵ of Eq. 3–4; ``ballistic_model_2d``:
m = 2), the swing's quintic (``swing``), and the juggle's ideal impact (``juggle_model``), its
camera's ballistic fit (``ball_flight``) and its stroke planner (``stroke_planner``).
"""
