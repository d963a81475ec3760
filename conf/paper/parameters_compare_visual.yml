fork:
  compare_visual:
    common:
      evaluate:
        camera_size: 224
