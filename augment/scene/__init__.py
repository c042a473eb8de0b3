"""augment.scene"""
