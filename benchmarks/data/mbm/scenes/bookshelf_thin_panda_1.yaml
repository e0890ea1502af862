name: bookshelf_thin_panda_1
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
        x: 0.8500652996649785
        y: 0.656977940169887
        z: -0.26
      orientation:
        x: 0.0
        y: 0.0
        z: 0.07406844364750122
        w: 0.9972531602635496
    operation: 0
  - id: Can10
    header:
      frame_id: world
    primitives:
    - type: 3
      dimensions:
      - 0.14
      - 0.03
    primitive_poses:
    - position:
        x: 0.5635231971013581
        y: 0.5445978092852528
        z: 0.74
      orientation:
        x: 0.0
        y: 0.0
        z: 0.07406844364750122
        w: 0.9972531602635496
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
        x: 0.5648666492418756
        y: 0.535603619807961
        z: -0.26
      orientation:
        x: 0.0
        y: 0.0
        z: 0.07406844364750122
        w: 0.9972531602635496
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
        x: 0.9528391920020695
        y: -0.03107623989384872
        z: -0.01000000000000001
      orientation:
        x: 0.0
        y: 0.0
        z: 0.07406844364750122
        w: 0.9972531602635496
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
        x: 0.6421269825672721
        y: 0.01835848985513204
        z: -0.01000000000000001
      orientation:
        x: 0.0
        y: 0.0
        z: 0.07406844364750122
        w: 0.9972531602635496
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
        x: 0.8900310369932533
        y: 0.3894139508849878
        z: 0.24
      orientation:
        x: 0.0
        y: 0.0
        z: 0.07406844364750122
        w: 0.9972531602635496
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
        x: 0.5668968044975056
        y: 0.5220120667583499
        z: 0.24
      orientation:
        x: 0.0
        y: 0.0
        z: 0.07406844364750122
        w: 0.9972531602635496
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
        x: 0.9804482365907565
        y: -0.215914218730974
        z: 0.49
      orientation:
        x: 0.0
        y: 0.0
        z: 0.07406844364750122
        w: 0.9972531602635496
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
        x: 0.638174686756252
        y: 0.04481845543375737
        z: 0.49
      orientation:
        x: 0.0
        y: 0.0
        z: 0.07406844364750122
        w: 0.9972531602635496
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
        x: 0.8630043287374141
        y: 0.5703532844639887
        z: 0.74
      orientation:
        x: 0.0
        y: 0.0
        z: 0.07406844364750122
        w: 0.9972531602635496
    operation: 0
  - id: leg_bl
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 0.04
      - 0.04
      - 1.64
    primitive_poses:
    - position:
        x: 1.187793667936158
        y: -0.2502361728488653
        z: 0.12
      orientation:
        x: 0.0
        y: 0.0
        z: 0.07406844364750123
        w: 0.9972531602635496
    operation: 0
  - id: leg_br
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 0.04
      - 0.04
      - 1.64
    primitive_poses:
    - position:
        x: 1.040063688929612
        y: 0.7387915584624085
        z: 0.12
      orientation:
        x: 0.0
        y: 0.0
        z: 0.07406844364750123
        w: 0.9972531602635496
    operation: 0
  - id: leg_fl
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 0.04
      - 0.04
      - 1.64
    primitive_poses:
    - position:
        x: 0.5943770291493937
        y: -0.3388741602527932
        z: 0.12
      orientation:
        x: 0.0
        y: 0.0
        z: 0.07406844364750123
        w: 0.9972531602635496
    operation: 0
  - id: leg_fr
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 0.04
      - 0.04
      - 1.64
    primitive_poses:
    - position:
        x: 0.4466470501428472
        y: 0.6501535710584807
        z: 0.12
      orientation:
        x: 0.0
        y: 0.0
        z: 0.07406844364750123
        w: 0.9972531602635496
    operation: 0
  - id: shelf_bottom
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 0.62
      - 1.0
      - 0.04
    primitive_poses:
    - position:
        x: 0.8172203590395026
        y: 0.1999586991048077
        z: -0.35
      orientation:
        x: 0.0
        y: 0.0
        z: 0.07406844364750123
        w: 0.9972531602635496
    operation: 0
  - id: shelf_middle
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 0.62
      - 1.0
      - 0.04
    primitive_poses:
    - position:
        x: 0.8172203590395026
        y: 0.1999586991048077
        z: 0.15
      orientation:
        x: 0.0
        y: 0.0
        z: 0.07406844364750123
        w: 0.9972531602635496
    operation: 0
  - id: shelf_middle_bottom
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 0.62
      - 1.0
      - 0.04
    primitive_poses:
    - position:
        x: 0.8172203590395026
        y: 0.1999586991048077
        z: -0.09999999999999998
      orientation:
        x: 0.0
        y: 0.0
        z: 0.07406844364750123
        w: 0.9972531602635496
    operation: 0
  - id: shelf_middle_top
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 0.62
      - 1.0
      - 0.04
    primitive_poses:
    - position:
        x: 0.8172203590395026
        y: 0.1999586991048077
        z: 0.4000000000000001
      orientation:
        x: 0.0
        y: 0.0
        z: 0.07406844364750123
        w: 0.9972531602635496
    operation: 0
  - id: shelf_top
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 0.62
      - 1.0
      - 0.04
    primitive_poses:
    - position:
        x: 0.8172203590395026
        y: 0.1999586991048077
        z: 0.6500000000000001
      orientation:
        x: 0.0
        y: 0.0
        z: 0.07406844364750123
        w: 0.9972531602635496
    operation: 0
  - id: shelf_top_top
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 0.62
      - 1.0
      - 0.04
    primitive_poses:
    - position:
        x: 0.8172203590395026
        y: 0.1999586991048077
        z: 0.9000000000000001
      orientation:
        x: 0.0
        y: 0.0
        z: 0.07406844364750123
        w: 0.9972531602635496
    operation: 0
  - id: shelf_vert
    header:
      frame_id: world
    primitives:
    - type: 1
      dimensions:
      - 0.62
      - 0.04
      - 1.4
    primitive_poses:
    - position:
        x: 0.8172203590395026
        y: 0.1999586991048077
        z: 0.2000000000000001
      orientation:
        x: 0.0
        y: 0.0
        z: 0.07406844364750123
        w: 0.9972531602635496
    operation: 0
is_diff: false
