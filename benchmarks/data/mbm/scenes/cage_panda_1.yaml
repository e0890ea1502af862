name: cage_panda_1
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
  - id: Cube1
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 0.07
      - 0.07
      - 0.07
    primitive_poses:
    - position:
        x: 0.7444402652852363
        y: -0.1411031622851692
        z: 0.2599367587044526
      orientation:
        x: 0.0
        y: 0.0
        z: -0.03996434360673529
        w: 0.999201106504633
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
        x: 0.7444402652852363
        y: -0.1411031622851692
        z: 0.1799367587044526
      orientation:
        x: 0.0
        y: 0.0
        z: -0.03996434360673529
        w: 0.999201106504633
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
        x: 1.093322261153294
        y: -0.1690558537319761
        z: 0.5399367587044527
      orientation:
        x: 0.0
        y: 0.0
        z: -0.03996434360673529
        w: 0.999201106504633
    operation: 0
  - id: side_cap
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 0.65
      - 0.65
      - 0.04
    primitive_poses:
    - position:
        x: 0.7942805504092445
        y: -0.1450964039204273
        z: 0.8899367587044525
      orientation:
        x: 0.0
        y: 0.0
        z: -0.03996434360673529
        w: 0.999201106504633
    operation: 0
  - id: side_frontA
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 0.04
      - 0.7
      - 0.04
    primitive_poses:
    - position:
        x: 0.3955582694171783
        y: -0.1131504708383623
        z: 0.3399367587044526
      orientation:
        x: 0.0
        y: 0.0
        z: -0.03996434360673529
        w: 0.999201106504633
    operation: 0
  - id: side_frontB
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 0.04
      - 0.7
      - 0.04
    primitive_poses:
    - position:
        x: 0.3955582694171783
        y: -0.1131504708383623
        z: 0.6399367587044525
      orientation:
        x: 0.0
        y: 0.0
        z: -0.03996434360673529
        w: 0.999201106504633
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
        x: 0.7164875738384294
        y: -0.4899851581532272
        z: 0.5399367587044527
      orientation:
        x: 0.0
        y: 0.0
        z: -0.03996434360673529
        w: 0.999201106504633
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
        x: 0.7723929567320432
        y: 0.2077788335828888
        z: 0.5399367587044527
      orientation:
        x: 0.0
        y: 0.0
        z: -0.03996434360673529
        w: 0.999201106504633
    operation: 0
is_diff: false
