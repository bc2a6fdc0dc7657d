# Does perfect steering make the detector sure? The oracle (steering by the
# ground-truth box), servo and a still camera, for every shipped detector, by
# day, at dusk and at night, in each weather preset (taken in turn, one per
# episode), on every route. Episodes stop at 128 actions: the oracle succeeds
# in 20-60 when the premise holds.
name: premise
description: Oracle, servo and a still camera over lighting x weather x route, every detector (the premise table)
table: premise
detectors: [yolov8n-onnx, ssdlite-onnx, frcnn-onnx, yolox-nano-onnx]
policies: [oracle]
primary_policy: oracle
baselines: [servo, static]
cells:
  - {name: near day, distribution: {routes: [near], hours: [8.5, 16.0]}, cycle: {weathers: [clear, overcast, fog, rain, snow]}}
  - {name: near dusk, distribution: {routes: [near], hours: [17.4, 18.35]}, cycle: {weathers: [clear, overcast, fog, rain, snow]}}
  - {name: near night, distribution: {routes: [near], hours: [20.0, 28.0]}, cycle: {weathers: [clear, overcast, fog, rain, snow]}}
  - {name: medium day, distribution: {routes: [medium], hours: [8.5, 16.0]}, cycle: {weathers: [clear, overcast, fog, rain, snow]}}
  - {name: medium dusk, distribution: {routes: [medium], hours: [17.4, 18.35]}, cycle: {weathers: [clear, overcast, fog, rain, snow]}}
  - {name: medium night, distribution: {routes: [medium], hours: [20.0, 28.0]}, cycle: {weathers: [clear, overcast, fog, rain, snow]}}
  - {name: far day, distribution: {routes: [far], hours: [8.5, 16.0]}, cycle: {weathers: [clear, overcast, fog, rain, snow]}}
  - {name: far dusk, distribution: {routes: [far], hours: [17.4, 18.35]}, cycle: {weathers: [clear, overcast, fog, rain, snow]}}
  - {name: far night, distribution: {routes: [far], hours: [20.0, 28.0]}, cycle: {weathers: [clear, overcast, fog, rain, snow]}}
  - {name: drive day, distribution: {routes: [drive], hours: [8.5, 16.0]}, cycle: {weathers: [clear, overcast, fog, rain, snow], speed_levels: [1, 2, 3, 4, 5, 6, 7]}}
  - {name: drive dusk, distribution: {routes: [drive], hours: [17.4, 18.35]}, cycle: {weathers: [clear, overcast, fog, rain, snow], speed_levels: [1, 2, 3, 4, 5, 6, 7]}}
  - {name: drive night, distribution: {routes: [drive], hours: [20.0, 28.0]}, cycle: {weathers: [clear, overcast, fog, rain, snow], speed_levels: [1, 2, 3, 4, 5, 6, 7]}}
  # the daylight driving goal (85%) at 6 episodes a detector meant 6 of 6: 21 more episodes at
  # paper scale, every daylight weather at every speed level once (3 x 7, cycled together)
  - {name: drive day every speed, distribution: {routes: [drive], hours: [8.5, 16.0]}, cycle: {weathers: [clear, overcast, rain], speed_levels: [1, 2, 3, 4, 5, 6, 7]}, episodes: {quick: 0, paper: 21}}
episodes: {quick: 2, paper: 10}
max_steps: 128
seed: 700
