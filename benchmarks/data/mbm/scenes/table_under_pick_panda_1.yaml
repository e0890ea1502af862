name: table_under_pick_panda_1
robot_model_name: panda
fixed_frame_transforms:
- header:
    frame_id: world
  child_frame_id: world
  transform:
    translation:
      x: 0
      y: 0
      z: 0
    rotation:
      x: 0
      y: 0
      z: 0
      w: 1
world:
  collision_objects:
  - id: Can1
    header:
      frame_id: world
    primitives:
    - type: 3
      dimensions:
      - 0.12
      - 0.03
    primitive_poses:
    - position:
        x: 0.5268272843683661
        y: 0.7400179940187637
        z: 0.3616124775462733
      orientation:
        x: 0.0
        y: 0.0
        z: 0.4762802433333986
        w: 0.8792935401845499
    operation: 0
  - id: Cube
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 0.25
      - 0.25
      - 0.25
    primitive_poses:
    - position:
        x: 0.1128155305399021
        y: 0.798724733323042
        z: 0.4116124775462732
      orientation:
        x: 0.0
        y: 0.0
        z: -0.1817533228580468
        w: 0.983344156249509
    operation: 0
  - id: Object1
    header:
      frame_id: world
    primitives:
    - type: 3
      dimensions:
      - 0.35
      - 0.05
    primitive_poses:
    - position:
        x: 0.797101374478081
        y: 1.140787099236939
        z: 0.4116124775462732
      orientation:
        x: 0.0
        y: 0.0
        z: 0.9355558092893975
        w: 0.3531788890985141
    operation: 0
  - id: Object2
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 0.2
      - 0.02
      - 0.4
    primitive_poses:
    - position:
        x: 0.7832509118177113
        y: 0.8604486620285821
        z: 0.4616124775462733
      orientation:
        x: 0.0
        y: 0.0
        z: -0.1504584681212181
        w: 0.988616330722195
    operation: 0
  - id: Object3
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 0.02
      - 0.2
      - 0.4
    primitive_poses:
    - position:
        x: 0.2680951705644923
        y: 0.714906675957876
        z: 0.4616124775462733
      orientation:
        x: 0.0
        y: 0.0
        z: 0.8983427170400367
        w: 0.4392953024346207
    operation: 0
  - id: Object4
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 0.2
      - 0.05
      - 0.35
    primitive_poses:
    - position:
        x: 0.6268644513253899
        y: 0.4916958579135364
        z: 0.4616124775462733
      orientation:
        x: 0.0
        y: 0.0
        z: -0.06501084726517412
        w: 0.9978845573200661
    operation: 0
  - id: Object5
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 0.2
      - 0.05
      - 0.35
    primitive_poses:
    - position:
        x: 0.4512940745231347
        y: 0.9446036106429364
        z: 0.4616124775462733
      orientation:
        x: 0.0
        y: 0.0
        z: 0.4574109936622032
        w: 0.8892554092480719
    operation: 0
  - id: table_leg_left_back
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 0.05
      - 0.05
      - 0.7
    primitive_poses:
    - position:
        x: 0.1393428886260648
        y: 1.783804743443967
        z: -0.08838752245372677
      orientation:
        x: 0.0
        y: 0.0
        z: 0.4762802433333986
        w: 0.8792935401845499
    operation: 0
  - id: table_leg_left_front
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 0.05
      - 0.05
      - 0.7
    primitive_poses:
    - position:
        x: -0.3523399450324367
        y: 1.029982489138917
        z: -0.08838752245372677
      orientation:
        x: 0.0
        y: 0.0
        z: 0.4762802433333986
        w: 0.8792935401845499
    operation: 0
  - id: table_leg_right_back
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 0.05
      - 0.05
      - 0.7
    primitive_poses:
    - position:
        x: 1.563229368980047
        y: 0.8550705020890192
        z: -0.08838752245372677
      orientation:
        x: 0.0
        y: 0.0
        z: 0.4762802433333986
        w: 0.8792935401845499
    operation: 0
  - id: table_leg_right_front
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 0.05
      - 0.05
      - 0.7
    primitive_poses:
    - position:
        x: 1.071546535321545
        y: 0.1012482477839698
        z: -0.08838752245372677
      orientation:
        x: 0.0
        y: 0.0
        z: 0.4762802433333986
        w: 0.8792935401845499
    operation: 0
  - id: table_top
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 1.2
      - 2.0
      - 0.04
    primitive_poses:
    - position:
        x: 0.6054447119738052
        y: 0.9425264956139682
        z: 0.2616124775462732
      orientation:
        x: 0.0
        y: 0.0
        z: 0.4762802433333986
        w: 0.8792935401845499
    operation: 0
is_diff: false
