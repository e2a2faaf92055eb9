# A show for the default scene: `pixelsand show config/shows/demo.yaml` while the node runs.
node: /pixelsand
events:
  - {at: 0.5, set: {explosion_strength: 1800.0, explosion_radius: 40.0}}
  - {at: 1.0, explosion: {x: 160.0, y: 220.0}}
  - {at: 2.5, force: {x: 400.0, y: 0.0}}          # a wind to the right, with gravity
  - {at: 4.0, force: {x: 0.0, y: 0.0}}
  - {at: 4.5, set: {gravity: [0.0, -300.0]}}      # sand falls up
  - {at: 6.5, set: {gravity: [0.0, 300.0]}}
  - {at: 7.0, set: {explosions.explosion0.enabled: false}}   # the default scene's big blast, off
  - {at: 8.0, pause: true}
  - {at: 9.0, pause: false}
  - {at: 10.0, reset: true}
  - {at: 10.5, set: {explosions.explosion0.enabled: true}}
  - {at: 12.0, scene: fireworks}                  # switch scenes live; waits until the node runs it
