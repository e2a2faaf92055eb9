# Hourglass: sand runs through the neck of a glass drawn in particles. A pin
# force holds every particle of the glass colour still, so the glass is an
# obstacle the sand piles against and slides along. Its angle of repose, 32°,
# is shallower than the glass anywhere, so none clings to it, and its neck is
# narrow enough that it runs at a steady rate until it is empty (about 190
# grains/s): all of it is through the neck (99 % after about 35 s) before, at
# 40 s, an accelerate force of twice gravity upward turns the glass over for
# 40 s, and the sand runs back. Keys: see README ("Scene files").
name: hourglass
canvas: {width: 180, height: 270}
precision: float
max_speed: 240.0
gravity: [0.0, 400.0]
borders: closed
sliding: true
resting: true             # settled sand rests (and costs nothing) until pushed
repose_angle: 32          # dry sand: 30-35°
seed: 3
image: builtin:hourglass
forces:
  - {kind: pin, color: [150, 200, 235]}
  - {kind: accelerate, vector: [0.0, -800.0], start: 40.0, duration: 40.0}
