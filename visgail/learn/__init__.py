"""The learners: the paper's networks and the cell-keypoint encoder, batched rollouts,
TRPO, the adversarial parts (GAN/WGAN discriminators, AIRL, DAC absorbing states), GAIL,
Behavioural Cloning, DAgger, evaluation and checkpoints.

Everything here takes an environment or a dataset from ``visgail.env`` and returns a
trained model or its metrics; nothing here knows of a notebook or a study.
"""
