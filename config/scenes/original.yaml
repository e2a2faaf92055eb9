# The original's own demo (Chaoat/pixelparticles, main.lua): a 504x304 canvas,
# max speed 500 px/s, the original's 8-bit encoding and rules (no sliding, no
# rest rule, a transfer ratio of 0.4), borders bouncing at 0.5, "windy ways"
# blowing out from (250, 150) with a strength of 50 and a noise cell of 50 px,
# and a source of 2000 grains a second in the square (230, 130)-(270, 170).
# Its clicks (explosions of 500 px/s, radius 300 px) come here on a timer.
name: original
canvas: {width: 504, height: 304}
precision: rgba8
max_speed: 500.0
gravity: [0.0, 0.0]
transfer_ratio: 0.4
borders: bounce
bounce: 0.5
sliding: false
resting: false
seed: 1
image: builtin:empty
forces:
  - {kind: noise_wind, strength: 50.0, cell: 50, point: [0.496, 0.493], seed: 1}
emitters:
  - {rect: [0.456, 0.428, 0.536, 0.559], rate: 2000, colors: [[255, 234, 99], [128, 80, 20]]}
explosions:               # radius 300 px: a fraction of the width
  - {at: 3.0, x: 0.25, y: 0.3, strength: 500.0, radius: 0.595, every: 6.0}
  - {at: 6.0, x: 0.75, y: 0.7, strength: 500.0, radius: 0.595, every: 6.0}
