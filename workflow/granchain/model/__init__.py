"""The model: inputs (scene), what follows from them (plan), and the physics they rest on."""
