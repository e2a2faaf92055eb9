# A wind-swept dune: noise wind from the left carves winding tracks, and the
# heap streams along them to the right, piling up at the far wall.
name: dune
canvas: {width: 320, height: 240}
max_speed: 240.0
gravity: [0.0, 200.0]
transfer_ratio: 0.4
borders: closed
sliding: true
seed: 2
image: builtin:heap
forces:
  - {kind: noise_wind, strength: 260.0, cell: 40, angle: -0.35, window: 3, seed: 4}
