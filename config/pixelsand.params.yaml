# Every parameter of the pixelsand node at its default (the built-in default
# scene). Use: ros2 run pixelsand_ros pixelsand_node --ros-args --params-file <this file>
# (read-only) = fixed at start; the others can be changed live with ros2 param set.
pixelsand:
  ros__parameters:
    scene: default              # (read-only) built-in scene name or a scene .yaml path
    width: 320                  # (read-only) canvas width, px
    height: 240                 # (read-only) canvas height, px
    rate: 30.0                  # frames per second, Hz [0.1, 240]
    max_speed: 240.0            # (read-only) bound on |v|, px/s; a step is 1/max_speed s
    precision: float            # (read-only) float | rgba8
    gravity: [0.0, 300.0]       # px/s², x right, y down
    transfer_ratio: 0.4         # share of a blocked mover's speed passed on [0, 1]
    borders: [closed, closed, closed, closed]   # left right top bottom: closed | open | bounce
    bounce: 0.5                 # factor at bounce borders [0, 1]
    sliding: true               # (read-only) granular sliding: sand piles up
    resting: true               # (read-only) rest rule: settled sand rests, and costs nothing, until pushed
    image: "builtin:pour"       # PNG path or builtin:NAME; setting it resets the canvas
    frame_id: pixelsand         # header.frame_id of published images
    reliability: reliable       # (read-only) reliable | best_effort
    depth: 1                    # (read-only) QoS history depth [1, 100]
    seed: 1                     # (read-only) tie-break seed
    time_scale: 1.0             # simulated seconds per real second [0, 100]
    max_substeps_per_frame: 16  # cap on steps per frame; beyond it time is dropped
    explosion_strength: 600.0   # px/s, for ~/explosion messages with z <= 0
    explosion_radius: 40.0      # px
    encoding: rgba8             # ~/image encoding: rgba8 | rgb8 | bgr8 | mono8
    backend: gl                 # (read-only) gl | numpy
    speed_lines: 0.0            # fading trails on ~/image only, fade per frame [0, 0.99]; 0 = off
    status_period: 0.0          # s between status log lines; 0 = off
