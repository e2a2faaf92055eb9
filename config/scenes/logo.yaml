# A logo that collects itself: scattered sand flows along the shortest way
# into the letters and, braked, creeps inward to fill them from the middle out.
name: logo
canvas: {width: 320, height: 240}
max_speed: 240.0
gravity: [0.0, 0.0]
transfer_ratio: 0.4
borders: closed
sliding: true             # what arrives last slumps into mounds on the letters' edges
seed: 9
image: builtin:scatter
forces:
  - {kind: collect, target: builtin:logo, strength: 220.0, brake: 25.0}
