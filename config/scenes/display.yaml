# Display-sized (1920x1080): a stream of sand poured from the top onto a landscape
# of dunes, blasted apart every few seconds. What a step costs follows the sand
# that moves (the stream, the heap's slopes, a blast's debris), not the canvas:
# see docs/PERFORMANCE.md.
name: display
canvas: {width: 1920, height: 1080}
max_speed: 240.0
gravity: [0.0, 400.0]
transfer_ratio: 0.4
borders: closed
sliding: true
resting: true             # settled sand rests (and costs nothing) until pushed
seed: 5
image: builtin:dunes
emitters:                 # a stream 3 % of the width, poured from the top edge
  - {rect: [0.485, 0.0, 0.515, 0.02], rate: 3000, colors: [[240, 200, 120], [200, 140, 70]], speed: [0.0, 120.0]}
explosions:
  - {at: 4.0, x: 0.5, y: 0.86, strength: 1500.0, radius: 0.08, every: 4.0}
  - {at: 6.0, x: 0.25, y: 0.9, strength: 900.0, radius: 0.05, every: 8.0}
  - {at: 10.0, x: 0.75, y: 0.9, strength: 900.0, radius: 0.05, every: 8.0}
