"""augment.run"""
