name: bookshelf_tall_panda_1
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
        x: 0.4220889726278536
        y: 1.013326674029394
        z: 0.6799999999999999
      orientation:
        x: 0.0
        y: 0.0
        z: 0.5307980692936275
        w: 0.8474983242662829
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
        x: 0.4356083481018224
        y: 0.784471408365997
        z: 0.6799999999999999
      orientation:
        x: 0.0
        y: 0.0
        z: 0.5307980692936275
        w: 0.8474983242662829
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
        x: -0.02990643173412699
        y: 0.7880285635228469
        z: 0.6799999999999999
      orientation:
        x: 0.0
        y: 0.0
        z: 0.5307980692936275
        w: 0.8474983242662829
    operation: 0
  - id: Can4
    header:
      frame_id: world
    primitives:
    - type: 3
      dimensions:
      - 0.14
      - 0.03
    primitive_poses:
    - position:
        x: 0.5630497409955773
        y: 0.9449369088030931
        z: 0.08000000000000007
      orientation:
        x: 0.0
        y: 0.0
        z: 0.5307980692936275
        w: 0.8474983242662829
    operation: 0
  - id: Can5
    header:
      frame_id: world
    primitives:
    - type: 3
      dimensions:
      - 0.14
      - 0.03
    primitive_poses:
    - position:
        x: 0.4292527614666601
        y: 0.7875549406344952
        z: 0.08000000000000007
      orientation:
        x: 0.0
        y: 0.0
        z: 0.5307980692936275
        w: 0.8474983242662829
    operation: 0
  - id: Can6
    header:
      frame_id: world
    primitives:
    - type: 3
      dimensions:
      - 0.14
      - 0.03
    primitive_poses:
    - position:
        x: 0.3317460497367507
        y: 0.6125660672006021
        z: 0.08000000000000007
      orientation:
        x: 0.0
        y: 0.0
        z: 0.5307980692936275
        w: 0.8474983242662829
    operation: 0
  - id: Can7
    header:
      frame_id: world
    primitives:
    - type: 3
      dimensions:
      - 0.14
      - 0.03
    primitive_poses:
    - position:
        x: 0.5110263434940255
        y: 0.9701770375467466
        z: 0.3800000000000001
      orientation:
        x: 0.0
        y: 0.0
        z: 0.5307980692936275
        w: 0.8474983242662829
    operation: 0
  - id: Can8
    header:
      frame_id: world
    primitives:
    - type: 3
      dimensions:
      - 0.14
      - 0.03
    primitive_poses:
    - position:
        x: 0.02531960695836744
        y: 0.9835306998746576
        z: 0.3800000000000001
      orientation:
        x: 0.0
        y: 0.0
        z: 0.5307980692936275
        w: 0.8474983242662829
    operation: 0
  - id: Can9
    header:
      frame_id: world
    primitives:
    - type: 3
      dimensions:
      - 0.14
      - 0.03
    primitive_poses:
    - position:
        x: 0.5528563639447821
        y: 0.5052902439137068
        z: 0.3800000000000001
      orientation:
        x: 0.0
        y: 0.0
        z: 0.5307980692936275
        w: 0.8474983242662829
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
        x: 0.4876412092940867
        y: 1.092670818098482
        z: 0.0
      orientation:
        x: 0.0
        y: 0.0
        z: 0.5307980692936275
        w: 0.8474983242662828
    operation: 0
  - id: shelf_middle_bottom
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
        x: 0.4876412092940867
        y: 1.092670818098482
        z: 0.3
      orientation:
        x: 0.0
        y: 0.0
        z: 0.5307980692936275
        w: 0.8474983242662828
    operation: 0
  - id: shelf_middle_top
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
        x: 0.4876412092940867
        y: 1.092670818098482
        z: 0.6000000000000001
      orientation:
        x: 0.0
        y: 0.0
        z: 0.5307980692936275
        w: 0.8474983242662828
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
        x: 0.4876412092940867
        y: 1.092670818098482
        z: 0.9000000000000001
      orientation:
        x: 0.0
        y: 0.0
        z: 0.5307980692936275
        w: 0.8474983242662828
    operation: 0
  - id: side_left
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 1.3
      - 0.04
      - 1.64
    primitive_poses:
    - position:
        x: 0.9374916835442142
        y: 0.874417408464324
        z: 0.12
      orientation:
        x: 0.0
        y: 0.0
        z: 0.5307980692936275
        w: 0.8474983242662828
    operation: 0
  - id: side_right
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 1.3
      - 0.04
      - 1.64
    primitive_poses:
    - position:
        x: 0.03779073504395922
        y: 1.310924227732639
        z: 0.12
      orientation:
        x: 0.0
        y: 0.0
        z: 0.5307980692936275
        w: 0.8474983242662828
    operation: 0
is_diff: false
