# Every parameter of the pixelsand node at its default (the built-in default scene).
# Made by `pixelsand params --format yaml` from pixelsand_ros/ros/parameters.py and the settings of
# SimConfig (pixelsand_ros/config.py); do not edit by hand.
# Use: ros2 run pixelsand_ros pixelsand_node --ros-args --params-file <this file>
# (any node name or namespace: the key /** matches them all)
/**:
  ros__parameters:
    # the scene that runs, which gives the defaults of the simulation's parameters and image; setting it switches to that scene live (the old one runs on until the new one is ready; values given on the command line still apply, those set since go back to the new scene's); a built-in scene (colorsort, default, display, dune, fireworks, fountain, hourglass, logo, original, sandbox) or a path to a .yaml file
    scene: default
    # canvas width; [1, 16384] px; read-only: fixed at start
    width: 320
    # canvas height; [1, 16384] px; read-only: fixed at start
    height: 240
    # bound on |v|; one step lasts 1/max_speed s; [1, 100000] px/s; read-only: fixed at start
    max_speed: 240.0
    # 32-bit speed and move, or the original's 8-bit encoding; one of: float, rgba8; read-only: fixed at start
    precision: float
    # uniform acceleration [x, y], x right, y down (plus ~/force; taken from ~/imu instead once it speaks while imu_scale > 0); px/s²; two numbers, each in [-1000000000, 1000000000], also with ~/force added
    gravity: [0.0, 300.0]
    # share of a blocked mover's speed passed to the particle it hits; [0, 1]
    transfer_ratio: 0.4
    # seed of the tie-break order (same seed and inputs: same frames); [0, 9223372036854775807]; read-only: fixed at start
    seed: 1
    # left, right, top, bottom (one value: all four sides); each one of: closed, open, bounce; 1 or 4 values
    borders: [closed, closed, closed, closed]
    # factor on the reflected speed at bounce borders; [0, 1]
    bounce: 0.5
    # auto: OpenGL on a hardware GL renderer, else the compiled CPU backend; or gl, cpu, numpy (the reference) by name; one of: auto, gl, cpu, numpy; read-only: fixed at start
    backend: auto
    # worker threads of the CPU backend; 0 = every core the process may use; [0, 256]; read-only: fixed at start
    threads: 0
    # most memory the backends may take; a larger canvas is refused at start; 0 = what the machine has available then; [0, 1048576] GiB; read-only: fixed at start
    max_memory: 0.0
    # granular sliding: blocked sand takes a free move 45° off its own, so it piles; read-only: fixed at start
    sliding: true
    # the rest rule: settled sand rests until pushed and costs nothing; read-only: fixed at start
    resting: true
    # the sand's angle of repose: heaps, slopes and walls shed sand steeper than it; 0 = off (sliding alone: 45° for sand that arrives slowly); [0, 45] deg; 0 (off) or at least 15; needs sliding and resting; read-only: fixed at start
    repose_angle: 0.0
    # frames per second; [0.1, 240] Hz
    rate: 30.0
    # initial image; setting it decodes it before the reply (refused, changing nothing, if it will not load) and resets the canvas on the next tick; a PNG path or builtin:NAME (hourglass, dunes, sandbox, pour, heap, sparks, confetti, logo, scatter, full, empty, dense); at most 8192x8192 pixels
    image: "builtin:pour"
    # header.frame_id of the published frames; any string
    frame_id: pixelsand
    # QoS reliability of the image topics; one of: reliable, best_effort; read-only: fixed at start
    reliability: reliable
    # QoS history depth of the image topics; [1, 100]; read-only: fixed at start
    depth: 1
    # simulated seconds per real second; [0, 100]
    time_scale: 1.0
    # cap on steps per frame, time beyond it dropped and counted; 0 = the steps of two frame periods at rate and time_scale; [0, 1000000]
    max_substeps_per_frame: 0
    # strength of ~/explosion and clicks when z <= 0; [0, 1000000000] px/s
    explosion_strength: 600.0
    # radius of ~/explosion and clicks; [0.1, 1000000] px
    explosion_radius: 40.0
    # encoding of ~/image (and ~/image/compressed); one of: rgba8, rgb8, bgr8, mono8
    encoding: rgba8
    # fading trails on ~/image only, never in the state: the fade per frame; 0 = off; [0, 0.99]
    speed_lines: 0.0
    # gravity from ~/imu (sensor_msgs/Imu): px/s² of gravity per m/s² of measured linear acceleration; 0 = off (gravity from the gravity parameter); [0, 1000000] px/s² per m/s²
    imu_scale: 0.0
    # the ~/imu axes that point along image x (right) and image y (down); a leading - flips one; each one of: x, -x, y, -y, z, -z; 2 values on different axes
    imu_axes: [-y, -z]
    # seconds between status log lines; 0 = none; [0, 3600] s
    status_period: 0.0
    # TF frame the canvas lies in: ~/cloud and ~/map in it, inputs whose frame_id is it in metres; empty = off; a frame name, or empty; read-only: fixed at start
    world_frame: ""
    # size of a pixel in world_frame; [1e-06, 1000000] m/px
    resolution: 0.01
    # pose in world_frame of the canvas's bottom-left corner [x, y, yaw], as nav_msgs/MapMetaData places a map; m, m, rad; three finite numbers
    origin: [0.0, 0.0, 0.0]
    # ~/walls map cells at or above this are walls (map_server's occupied threshold); unknown (-1) cells are free; [1, 100]
    wall_threshold: 65
    # colour the walls and bodies are drawn in on ~/image (they are no particles); alpha 0 = not drawn; RGBA; four integers, each in [0, 255]
    wall_color: [110, 112, 128, 255]
    # the bodies that push sand: for each name a footprint topic ~/bodies/NAME (geometry_msgs/PolygonStamped, in world_frame or pixels); at most 8 names of letters, digits and _; read-only: fixed at start
    bodies: []
    # a body whose footprint is not renewed for this long is taken away; [0.01, 3600] s
    body_timeout: 1.0
