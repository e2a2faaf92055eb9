# Fireworks: clusters of coloured sand burst one after another and rain down
# on bouncy walls.
name: fireworks
canvas: {width: 320, height: 240}
max_speed: 300.0
gravity: [0.0, 120.0]
transfer_ratio: 0.5
borders: [bounce, bounce, bounce, closed]
bounce: 0.6
sliding: true
resting: true             # settled sand rests (and costs nothing) until pushed
seed: 7
image: builtin:sparks
explosions:               # each burst fires where its cluster has fallen to by then
  - {at: 0.2, x: 0.25, y: 0.31, strength: 900.0, radius: 0.12, every: 4.0}
  - {at: 0.5, x: 0.5, y: 0.26, strength: 1100.0, radius: 0.12, every: 4.0}
  - {at: 0.8, x: 0.75, y: 0.46, strength: 900.0, radius: 0.12, every: 4.0}
  - {at: 2.5, x: 0.5, y: 0.97, strength: 3000.0, radius: 0.35, every: 4.0}
