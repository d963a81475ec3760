# The paper's distractor experiment (section 5.3): the visual policy on evaluate_visual's
# training goals (the single-task and long-horizon conditionals) again, with 2 and 4 objects
# added to the kitchen at evaluation only (`dvc repro evaluate_visual_scenes@kitchen_visual`).
kitchen_visual:
  evaluate_visual_scenes:
    rollouts_per_goal: 5        # evaluate_visual's: knobs 20 trials, the others 10
    max_steps: 300
    stop_at_goal: true
    workers: 2
    videos: 2
    camera_size: 96
    seed: 0
    scene_variants:
      distractors2: {distractors: 2}
      distractors4: {distractors: 4}
