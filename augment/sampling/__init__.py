"""augment.sampling"""
