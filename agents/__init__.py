"""PPO with RND curiosity and symmetry augmentation, on Brax's PPO building blocks."""
