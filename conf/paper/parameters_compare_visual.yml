fork:
  compare_visual:
    common:
      evaluate:
        camera_size: 224
kitchen_visual:
  compare_visual:
    common:
      evaluate:
        camera_size: 224
