"""Courses: anchors (6D grasp poses) on randomized handrail pairs."""

from microgait.courses.anchors import Anchor, Course
from microgait.courses.handrails import CourseParams, generate_course

__all__ = ["Anchor", "Course", "CourseParams", "generate_course"]
