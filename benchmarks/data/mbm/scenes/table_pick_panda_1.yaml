name: table_pick_panda_1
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
        x: 0.308907161037877
        y: 0.8398608492910964
        z: 0.2984669621486253
      orientation:
        x: 0.0
        y: 0.0
        z: 0.4966790222940755
        w: 0.8679342998251661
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
        x: -0.04815510236526688
        y: 0.9893543728427527
        z: 0.3484669621486253
      orientation:
        x: 0.0
        y: 0.0
        z: 0.2514099244310241
        w: 0.9678807002402656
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
        x: 0.616307260337846
        y: 1.254309625355799
        z: 0.3484669621486253
      orientation:
        x: 0.0
        y: 0.0
        z: 0.168318681341508
        w: 0.985732631858891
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
        x: 0.6435179474935337
        y: 0.8962887843757334
        z: 0.3984669621486253
      orientation:
        x: 0.0
        y: 0.0
        z: -0.1166228298102158
        w: 0.9931762761801439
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
        x: 0.04297645749579548
        y: 0.8035588973640335
        z: 0.3984669621486253
      orientation:
        x: 0.0
        y: 0.0
        z: 0.1783025534953338
        w: 0.9839757107861167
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
        x: 0.4868833803316017
        y: 0.5599353312327671
        z: 0.3984669621486253
      orientation:
        x: 0.0
        y: 0.0
        z: 0.7212215305342637
        w: 0.6927044852560248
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
        x: 0.2779992982109255
        y: 1.156661196255501
        z: 0.3984669621486253
      orientation:
        x: 0.0
        y: 0.0
        z: 0.6512549303125986
        w: 0.7588590223114781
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
        x: -0.06394490383158022
        y: 1.844971828731937
        z: -0.1515330378513747
      orientation:
        x: 0.0
        y: 0.0
        z: 0.4966790222940755
        w: 0.8679342998251661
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
        x: -0.5199028116949825
        y: 1.069019261717155
        z: -0.1515330378513747
      orientation:
        x: 0.0
        y: 0.0
        z: 0.4966790222940755
        w: 0.8679342998251661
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
        x: 1.401743278307452
        y: 0.9837180027677326
        z: -0.1515330378513747
      orientation:
        x: 0.0
        y: 0.0
        z: 0.4966790222940755
        w: 0.8679342998251661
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
        x: 0.9457853704440493
        y: 0.2077654357529507
        z: -0.1515330378513747
      orientation:
        x: 0.0
        y: 0.0
        z: 0.4966790222940755
        w: 0.8679342998251661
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
        x: 0.4409202333062346
        y: 1.026368632242444
        z: 0.1984669621486253
      orientation:
        x: 0.0
        y: 0.0
        z: 0.4966790222940755
        w: 0.8679342998251661
    operation: 0
is_diff: false
