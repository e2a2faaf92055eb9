# Colour sorting: scattered sand of every red and green pulls itself toward
# the place its colour names, ((1 - r)·W, (1 - g)·H), into a gradient.
name: colorsort
canvas: {width: 256, height: 192}
max_speed: 240.0
gravity: [0.0, 0.0]
transfer_ratio: 0.4
borders: closed
sliding: false
seed: 5
image: builtin:confetti
forces:
  - {kind: color_sort, strength: 60.0, jitter: 2.0}   # a sideways wiggle: head-on grains slip past
