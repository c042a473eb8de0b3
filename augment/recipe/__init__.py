"""augment.recipe"""
