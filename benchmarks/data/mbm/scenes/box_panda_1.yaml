name: box_panda_1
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
      - 0.14
      - 0.03
    primitive_poses:
    - position:
        x: 0.5408380884576693
        y: 0.3580155146897772
        z: -0.3762264457751537
      orientation:
        x: 0.0
        y: 0.0
        z: 0.07406844364750122
        w: 0.9972531602635496
    operation: 0
  - id: base
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 0.7
      - 0.7
      - 0.04
    primitive_poses:
    - position:
        x: 0.5699634262116842
        y: 0.1630262043531711
        z: -0.4862264457751538
      orientation:
        x: 0.0
        y: 0.0
        z: 0.07406844364750123
        w: 0.9972531602635496
    operation: 0
  - id: side_back
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 0.04
      - 0.7
      - 0.7
    primitive_poses:
    - position:
        x: 0.9161231321706298
        y: 0.2147316970054624
        z: -0.1262264457751537
      orientation:
        x: 0.0
        y: 0.0
        z: 0.07406844364750123
        w: 0.9972531602635496
    operation: 0
  - id: side_cap
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 0.7
      - 0.7
      - 0.04
    primitive_poses:
    - position:
        x: 0.6688661993428116
        y: 0.1777992022538258
        z: 0.4237735542248464
      orientation:
        x: -0.0283616206065852
        y: 0.3818591884381666
        z: 0.068423335353746
        w: 0.9212477548743235
    operation: 0
  - id: side_front
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 0.04
      - 0.7
      - 0.6
    primitive_poses:
    - position:
        x: 0.2238037202527383
        y: 0.1113207117008799
        z: -0.2262264457751538
      orientation:
        x: 0.0
        y: 0.0
        z: 0.07406844364750123
        w: 0.9972531602635496
    operation: 0
  - id: side_left
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 0.7
      - 0.04
      - 0.7
    primitive_poses:
    - position:
        x: 0.6216689188639755
        y: -0.1831335016057747
        z: -0.1262264457751537
      orientation:
        x: 0.0
        y: 0.0
        z: 0.07406844364750123
        w: 0.9972531602635496
    operation: 0
  - id: side_right
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 0.7
      - 0.04
      - 0.7
    primitive_poses:
    - position:
        x: 0.5182579335593929
        y: 0.509185910312117
        z: -0.1262264457751537
      orientation:
        x: 0.0
        y: 0.0
        z: 0.07406844364750123
        w: 0.9972531602635496
    operation: 0
is_diff: false
