# An emitter fountain: two jets of coloured sand shoot up toward each other,
# cross, and fall out through the open bottom and sides: a steady state of
# emitted minus gone.
name: fountain
canvas: {width: 320, height: 240}
max_speed: 300.0
gravity: [0.0, 300.0]
transfer_ratio: 0.1        # grains that meet mid-air hardly push each other: the jets cross
borders: [open, open, closed, open]
sliding: true
resting: true             # settled sand rests (and costs nothing) until pushed
seed: 3
image: builtin:empty
emitters:                 # sparse jets: a dense stream jams itself (blocked moves are dropped)
  - {rect: [0.25, 0.8, 0.31, 0.9], rate: 150, colors: [[40, 120, 255], [120, 220, 255]], speed: [150.0, -250.0]}
  - {rect: [0.69, 0.8, 0.75, 0.9], rate: 150, colors: [[255, 200, 40], [255, 120, 40]], speed: [-150.0, -250.0]}
