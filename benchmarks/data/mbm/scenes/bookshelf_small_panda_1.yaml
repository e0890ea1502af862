name: bookshelf_small_panda_1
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
        x: 0.2477726773362563
        y: -1.073506349336661
        z: 0.2979866994332424
      orientation:
        x: 0.0
        y: 0.0
        z: -0.5233762232815127
        w: 0.8521017127688338
    operation: 0
  - id: Can2
    header:
      frame_id: world
    primitives:
    - type: 3
      dimensions:
      - 0.14
      - 0.03
    primitive_poses:
    - position:
        x: 0.7393954056403611
        y: -0.6000555361353568
        z: 0.2979866994332424
      orientation:
        x: 0.0
        y: 0.0
        z: -0.5233762232815127
        w: 0.8521017127688338
    operation: 0
  - id: Can3
    header:
      frame_id: world
    primitives:
    - type: 3
      dimensions:
      - 0.14
      - 0.03
    primitive_poses:
    - position:
        x: 0.1560952268922272
        y: -0.6715198999901434
        z: 0.2979866994332424
      orientation:
        x: 0.0
        y: 0.0
        z: -0.5233762232815127
        w: 0.8521017127688338
    operation: 0
  - id: shelf_bottom
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 1.2
      - 1.0
      - 0.04
    primitive_poses:
    - position:
        x: 0.5896088862799895
        y: -1.012333107355894
        z: 0.2179866994332423
      orientation:
        x: 0.0
        y: 0.0
        z: -0.5233762232815127
        w: 0.8521017127688338
    operation: 0
  - id: shelf_top
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 1.2
      - 1.0
      - 0.04
    primitive_poses:
    - position:
        x: 0.5896088862799895
        y: -1.012333107355894
        z: 0.5179866994332424
      orientation:
        x: 0.0
        y: 0.0
        z: -0.5233762232815127
        w: 0.8521017127688338
    operation: 0
  - id: side_left
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 1.2
      - 0.04
      - 0.34
    primitive_poses:
    - position:
        x: 0.1436391099993291
        y: -1.238410436259474
        z: 0.3679866994332422
      orientation:
        x: 0.0
        y: 0.0
        z: -0.5233762232815127
        w: 0.8521017127688338
    operation: 0
  - id: side_right
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 1.2
      - 0.04
      - 0.34
    primitive_poses:
    - position:
        x: 1.03557866256065
        y: -0.7862557784523139
        z: 0.3679866994332422
      orientation:
        x: 0.0
        y: 0.0
        z: -0.5233762232815127
        w: 0.8521017127688338
    operation: 0
is_diff: false
