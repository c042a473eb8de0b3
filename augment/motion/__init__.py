"""augment.motion"""
