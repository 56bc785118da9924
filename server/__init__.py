"""TacForcing policy server: model, training, evaluation and serving. Heavy modules load lazily."""
