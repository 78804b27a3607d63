# One step = one whole grasp attempt (kgad.envs.skill.GraspSkill): the planned sequence of the gripper's
# grasp strategy runs on the control-level env, the action choosing its free choices over the
# generic ranges of kgad.envs.skill.SkillRanges (env.ranges.<choice>=[low,high] to change one).
defaults:
  - /schema/env@_here_
  - /schema/skill_ranges@ranges

name: skill
