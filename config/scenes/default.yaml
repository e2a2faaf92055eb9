# The built-in default scene: sand poured from a column onto a floor, blown
# up again and again. Keys: see README ("Scene files").
name: default
canvas: {width: 320, height: 240}
precision: float
max_speed: 240.0          # px/s
gravity: [0.0, 300.0]     # px/s², y down
transfer_ratio: 0.4
borders: closed
sliding: true
resting: true             # settled sand rests (and costs nothing) until pushed
seed: 1
image: builtin:pour
explosions:               # x, y, radius: fractions of the canvas (radius of its width)
  - {at: 2.5, x: 0.5, y: 0.9, strength: 3000.0, radius: 0.25, every: 6.0}
  - {at: 4.5, x: 0.31, y: 0.95, strength: 700.0, radius: 0.14, every: 6.0}
  - {at: 6.5, x: 0.69, y: 0.95, strength: 700.0, radius: 0.14, every: 6.0}
