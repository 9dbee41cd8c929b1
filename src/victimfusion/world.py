"""WorldModel: being written in this session (feature tracking, fusion, classification)."""


class WorldModel:  # replaced by the real world model before this lands
    def __init__(self, *args, **kwargs):
        raise NotImplementedError("the world model is being written")
