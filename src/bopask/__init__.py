"""bopask: robot-ready spatial reasoning and VLM question-answer datasets from BOP scenes and RGB-D captures."""

__version__ = "0.1.0"
