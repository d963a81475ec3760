kitchen_visual:
  evaluate_visual_scenes:
    rollouts_per_goal: 1
    max_steps: 10
    videos: 1
    camera_size: 48
    scene_variants:
      distractors2: {distractors: 2}
