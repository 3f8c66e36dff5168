"""Gymnasium environments of flexrocket (imports nothing heavy: modules load on use)."""

ENV_ID = "flexrocket/FlexRocket-v0"
