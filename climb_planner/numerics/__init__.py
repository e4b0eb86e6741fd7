"""The numerics: the model, the sweep, the schemes, Newton and what composes them (no ROS)."""
