# The keypoint visual policy (issue 11, item 2):
#   kedro run --pipelines train_visual,evaluate_visual --env keypoints
# Per camera a spatial-softmax head reads the encode stage's layer4 feature map (32 keypoints,
# learnable temperature), trained jointly with C-BeT; goal frames pass through the same heads.
blockpush:
  train_visual:
    architecture: keypoint_cbet
    proprio_repeat: 32          # 2 x 2 x 32 = 128 proprio numbers beside 2 cameras x 32 keypoints x 2
    head_pretraining_steps: 0   # > 0: first pretrain each head as a spatial autoencoder of its camera's frames
    model:
      keypoints: 32
      head_precision: auto      # the heads' 1x1 convolutions: bfloat16 on CPUs with AMX / AVX512-BF16, else float32
    optimization:
      epochs: 50                # 19 minutes on 2 cores (1,920 samples/s)
    registered_model_name: cbet-blockpush-visual-keypoints
