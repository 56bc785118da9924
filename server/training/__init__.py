"""Training: demonstrations → chunk samples → the model's ``compute_loss``. Never imports serving."""
