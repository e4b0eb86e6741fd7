# climb_planner parameters and their defaults (units: ft, ft/s, rad, s).
# Use: ros2 run climb_planner climb_planner_node --ros-args --params-file <this file>
/**:
  ros__parameters:
    nodes: 10000                 # Euler steps N per plan (2 .. 1000000)
    tolerance: 1.0e-10           # relative Newton update bound (> 0)
    residual_tolerance: 1.0e-10  # relative discrete residual bound (> 0)
    max_iterations: 50           # Newton steps per plan (1 .. 1000)
    initial_altitude: 0.0        # h(0) [ft] when a request does not give it
    initial_x: 0.0               # x(0) [ft] when a request does not give it
    frame_id: map                # header.frame_id of ~/path
    path_max_poses: 500          # most poses in ~/path (decimated evenly, ends kept)
