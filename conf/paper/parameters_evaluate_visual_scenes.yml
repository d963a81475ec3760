# The distractor scenes render at the recorded frame size too.
kitchen_visual:
  evaluate_visual_scenes:
    camera_size: 224
