# Sandbox: a rover drives through a heap between map walls (a bank, a shelf, a kerb and a post:
# builtin:sandbox), pushing the sand ahead and aside, and backs out again. The node takes the same
# walls from a map on ~/walls and the rover's footprint on ~/bodies/NAME (docs/ROS.md); here the
# scene drives it. Keys: see docs/SCENES.md.
name: sandbox
canvas: {width: 320, height: 180}
precision: float
max_speed: 240.0
gravity: [0.0, 300.0]
borders: closed
sliding: true
resting: true
seed: 5
image: builtin:heap
walls: builtin:sandbox
driven_bodies:                         # (the node's own bodies come on ~/bodies/NAME)
  - name: rover                        # a blade on a low chassis, fractions of the canvas
    footprint: [[0.16, 0.92], [0.24, 0.92], [0.24, 0.80], [0.28, 0.80], [0.28, 0.995], [0.16, 0.995]]
    path: [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [6.0, 0.48, 0.0], [7.0, 0.48, 0.0], [11.0, 0.05, 0.0]]
