"""The model core: kinematics, dynamics, master arm, parameters (numpy, batched)."""
