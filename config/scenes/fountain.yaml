# An emitter fountain: two jets of coloured sand shoot up, cross, and
# fall out through the open bottom and sides: a steady state of emitted minus gone.
name: fountain
canvas: {width: 320, height: 240}
max_speed: 300.0
gravity: [0.0, 300.0]
transfer_ratio: 0.4
borders: [open, open, closed, open]
sliding: true
resting: true             # settled sand rests (and costs nothing) until pushed
seed: 3
image: builtin:empty
emitters:
  - {rect: [0.46, 0.86, 0.5, 0.9], rate: 900, colors: [[40, 120, 255], [120, 220, 255]], speed: [-45.0, -280.0]}
  - {rect: [0.5, 0.86, 0.54, 0.9], rate: 900, colors: [[255, 200, 40], [255, 120, 40]], speed: [45.0, -280.0]}
