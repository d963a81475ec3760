# Rollouts render at the recorded frame size the encoders were trained on.
fork:
  evaluate_visual:
    camera_size: 224
kitchen_visual:
  evaluate_visual:
    camera_size: 224
