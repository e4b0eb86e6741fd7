# climb_planner parameters and their defaults (units: ft, ft/s, rad, s).
# Use: ros2 run climb_planner climb_planner_node --ros-args --params-file <this file>
/**:
  ros__parameters:
    nodes: 10000                 # time steps N per plan (2 .. 1000000)
    accuracy: 0.0                # largest relative error vs the exact climb; 0: use nodes
    tolerance: 1.0e-10           # relative Newton update bound (> 0)
    residual_tolerance: 1.0e-10  # relative discrete residual bound (> 0)
    max_iterations: 50           # Newton iterations per grid (1 .. 1000)
    initial_altitude: 0.0        # h(0) [ft] when a request does not give it
    initial_x: 0.0               # x(0) [ft] when a request does not give it
    scheme: euler                # euler (the paper's), rk4 or rk8
    climb: shallow               # shallow (the paper's) or steep
    frame_id: map                # header.frame_id of ~/path
    path_max_poses: 500          # most poses in ~/path (2 .. 1000001), decimated evenly
    warm_start: false            # start from the last plan when it is close
    aircraft:                    # the paper's aircraft (section 3)
      mass: 264000.0             # m_f = 120000 (2.2)
      wing_area: 2662.4000000000005  # S_f = 260 (3.2)^2 [ft^2]
      angle_of_attack: 12.0      # a [deg]
      thrust_angle: 0.19         # e3 [rad]
      gravity: 32.0              # g [ft/s^2]
      sea_level_density: 0.00239  # rho0 [slug/ft^3]
      density_scale_height: 26600.0  # B9 [ft]
      lift_a2: -0.0005225        # C_L = lift_a2 a^2 + lift_a1 a + lift_a0
      lift_a1: 0.003506
      lift_a0: 0.70965           # 0.1577 (4.5)
      drag_a2: 0.0001432         # C_D = drag_a2 a^2 + drag_a1 a + drag_a0
      drag_a1: 0.0058
      drag_a0: 0.39672           # 0.2204 (1.8)
