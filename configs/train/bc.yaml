# Behaviour cloning (agents/learning/bc.py): the actor of an SB3 SAC + HER model trained on expert demonstrations
# (relopush demos). See docs/guide/demonstrations.rst.
seed: 0
net_arch: [256, 256]        # hidden widths of the actor (and of SAC's critics)
egocentric: true            # the networks also see the goals in the robot frame (agents.learning.rl.EgocentricExtractor)
epochs: 150
batch_size: 256
learning_rate: 0.001
weight_decay: 0.0
presquash_weight: 0.1       # regression of the pre-squash mean on atanh(action): reaches full speed and steering
std_weight: 0.01            # likelihood loss of the actor's log standard deviation (what SAC starts from)
successful_only: true       # train on the episodes the expert completed
min_speed: 0.4              # steps of the expert braking to a stop (|speed action| below this) left out
validation_fraction: 0.1    # episodes held out for the validation loss
eval_every: 50              # epochs between success-rate evaluations of the curve (0: only the final one)
curve_episodes: 50          # episodes per curve evaluation, seeds curve_seed, curve_seed + 1, ...
curve_seed: 1000000
eval_episodes: 500          # the final evaluation on held-out seeds eval_seed, eval_seed + 1, ...
eval_seed: 2000000
learning_starts: 100        # SAC's random-action steps when training goes on from the saved model
threads: 1
