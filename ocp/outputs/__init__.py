"""What is made from nominals: comparisons, figures, console reports, forward simulation (own
integrator and MuJoCo), the 3-D animation, sweeps, sensitivities, reachability and exports for
ROS 2. Everything here reads nominals or result folders and solves through :mod:`ocp.pipeline`."""
