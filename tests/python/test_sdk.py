"""The Python SDK in one process: qdfleet.run with Python tasks (tests/python/sdk_tasks.py),
the archive and checkpoints it gives back, and the errors of bad functions and input.
Run by ctest as python_sdk.<Test>.<case>, with PYTHONPATH=build/python:tests/python."""

import os
import signal
import subprocess
import sys
import tempfile
import threading
import unittest

import numpy as np

import qdfleet
import sdk_tasks

CONFIG = """
name: "sdk"
seed: 7
task {{ name: "sdk_sphere" external {{ genotype_dim: 6 genotype_lower: -5 genotype_upper: 5
        descriptor_lower: [0, 0] descriptor_upper: [1, 1] {extra} }} }}
archive {{ grid {{ shape: [10, 10] }} }}
emitter {{ map_elites {{ batch_size: 100 }} }}
budget {{ max_evaluations: {evaluations} }}
"""


def config(evaluations=3000, extra=""):
    return CONFIG.format(evaluations=evaluations, extra=extra)


class Run(unittest.TestCase):
    def setUp(self):
        self.scratch = tempfile.TemporaryDirectory(prefix="qdfleet-test-")
        self.out = os.path.join(self.scratch.name, "out")

    def tearDown(self):
        self.scratch.cleanup()

    def run_sdk(self, evaluate, **options):
        options.setdefault("out", self.out)
        options.setdefault("quiet", True)
        options.setdefault("no_plot", True)
        return qdfleet.run(options.pop("config", config()), evaluate, **options)

    def test_the_archive_comes_back_as_numpy_arrays_of_the_functions_results(self):
        a = self.run_sdk(sdk_tasks.sphere, workers=2)
        self.assertEqual(a["evaluations"], 3000)
        n = a["filled"]
        self.assertGreater(n, 50)
        self.assertEqual(a["genotypes"].shape, (n, 6))
        self.assertEqual(a["genotypes"].dtype, np.float32)
        self.assertEqual(a["descriptors"].shape, (n, 2))
        self.assertEqual(a["fitness"].dtype, np.float64)
        self.assertTrue(np.all(np.diff(a["cell"]) > 0))
        # Every elite's fitness and descriptor is what the function says of its genotype.
        fitness, descriptors, _ = sdk_tasks.sphere(a["genotypes"])
        np.testing.assert_array_equal(a["fitness"], fitness)
        np.testing.assert_array_equal(a["descriptors"], descriptors)
        self.assertAlmostEqual(a["qd_score"], float(np.sum(a["fitness"])), places=6)
        self.assertEqual(a["coverage"], 100.0 * n / 100)
        self.assertEqual(a["task"], "sdk_sphere@1")
        self.assertEqual(a["out_dir"], self.out)
        self.assertEqual(a["centroids"].shape, (100, 2))

    def test_a_run_is_a_function_of_its_seed_whatever_the_worker_threads(self):
        one = self.run_sdk(sdk_tasks.sphere, workers=1)["digest"]
        two = self.run_sdk(sdk_tasks.sphere, workers=3, out=self.out + "3")["digest"]
        other = self.run_sdk(sdk_tasks.sphere, out=self.out + "s", set=["seed: 8"])["digest"]
        self.assertEqual(one, two)
        self.assertNotEqual(one, other)

    def test_a_function_with_two_parameters_gets_the_episode_seeds(self):
        seen = []

        def evaluate(genotypes, seeds):
            seen.append((seeds.dtype, seeds.shape, len(genotypes)))
            return sdk_tasks.noisy_sphere(genotypes, seeds)

        a = self.run_sdk(evaluate)
        self.assertEqual(a["evaluations"], 3000)
        self.assertTrue(all(dtype == np.int64 and shape == (n,) for dtype, shape, n in seen))
        b = self.run_sdk(sdk_tasks.noisy_sphere, out=self.out + "b")
        self.assertEqual(a["digest"], b["digest"])

    def test_seeds_go_to_a_second_required_parameter_or_one_named_seeds(self):
        received = {}

        def with_option(genotypes, scale=1.0):  # an option with a default gets no seeds
            received["scale"] = scale
            return sdk_tasks.sphere(genotypes)

        def named(genotypes, seeds=None):
            received["seeds"] = seeds
            return sdk_tasks.sphere(genotypes)

        self.run_sdk(with_option, config=config(200))
        self.run_sdk(named, config=config(200), out=self.out + "n")
        self.assertEqual(received["scale"], 1.0)
        self.assertEqual(received["seeds"].dtype, np.int64)

    def test_integer_validity_is_non_zero_never_narrowed(self):
        def by_integers(genotypes):
            fitness, descriptors, _ = sdk_tasks.sphere(genotypes)
            return fitness, descriptors, np.where(genotypes[:, 0] >= 0, 256, 0)

        a = self.run_sdk(by_integers)
        self.assertGreater(a["filled"], 0)
        self.assertTrue(np.all(a["genotypes"][:, 0] >= 0))

    def test_one_program_at_a_time(self):
        inner = {}

        def nested(genotypes):
            if "error" not in inner:
                try:
                    built_in = 'task { name: "sphere_qdax" function { dimensions: 6 } }'
                    qdfleet.run(config(), None, set=[built_in], out=self.out + "inner")
                except qdfleet.ConfigError as e:
                    inner["error"] = str(e)
            return sdk_tasks.sphere(genotypes)

        self.run_sdk(nested, config=config(200))
        self.assertIn("another qdfleet.run or qdfleet.serve is running in this process", inner["error"])

    def test_threading_local_state_lives_as_long_as_the_worker_thread(self):
        local = threading.local()
        made = []

        def cached(genotypes):
            if not hasattr(local, "simulator"):  # built once per evaluation thread
                local.simulator = object()
                made.append(threading.get_ident())
            return sdk_tasks.sphere(genotypes)

        self.run_sdk(cached, workers=2, set=["scheduler { unit_size: 10 }"])
        # The start-up check's thread and at most the 2 evaluation threads.
        self.assertLessEqual(len(made), 3)

    def test_an_episodic_task_counts_the_steps_the_function_reports(self):
        a = self.run_sdk(sdk_tasks.walker, config=config(extra="episode_length: 10"))
        self.assertEqual(a["environment_steps"], 7 * 3000)

    def test_invalid_and_non_finite_candidates_stay_out_of_the_archive(self):
        a = self.run_sdk(sdk_tasks.half_invalid)
        self.assertGreater(a["filled"], 0)
        self.assertTrue(np.all(a["genotypes"][:, 0] >= 0))
        self.assertTrue(np.all(a["genotypes"][:, 5] >= 0))

    def test_a_function_that_raises_fails_its_units_and_the_run_completes(self):
        a = self.run_sdk(sdk_tasks.refuses_some, set=["scheduler { unit_size: 10 }"])
        self.assertEqual(a["evaluations"], 3000)
        self.assertGreater(a["quarantined"], 0)
        self.assertTrue(np.all(a["genotypes"][:, 0] <= 4.6))

    def test_the_wrong_return_values_are_refused_at_start_up_naming_the_problem(self):
        cases = {
            sdk_tasks.flat_descriptors: "descriptors has shape (4,), expected (4, 2)",
            sdk_tasks.string_valid: "valid has dtype <U3; it must hold booleans",
            sdk_tasks.two_values: "must return a tuple (fitness, descriptors, valid), it returned a tuple of 2",
            sdk_tasks.not_arrays: "fitness has dtype <U7; it must hold real numbers",
            sdk_tasks.returns_too_many: "fitness has shape (8,), expected (4,)",
            sdk_tasks.sphere: "must return a tuple (fitness, descriptors, valid, steps)",
        }
        for function, message in cases.items():
            extra = "episode_length: 5" if function is sdk_tasks.sphere else ""
            with self.subTest(function=function.__name__):
                with self.assertRaises(qdfleet.ConfigError) as e:
                    self.run_sdk(function, config=config(extra=extra))
                self.assertIn("task 'sdk_sphere@1': the evaluation fails on 4 genotypes", str(e.exception))
                self.assertIn(message, str(e.exception))
                self.assertFalse(os.path.exists(self.out))  # refused before it made its output directory

    def test_bad_input_is_a_config_error(self):
        with self.assertRaisesRegex(qdfleet.ConfigError, "descriptor_lower and descriptor_upper"):
            self.run_sdk(sdk_tasks.sphere, config=config().replace("descriptor_upper: [1, 1]", "descriptor_upper: 1"))
        with self.assertRaisesRegex(qdfleet.ConfigError, "evaluate must take"):
            self.run_sdk(lambda: None)
        with self.assertRaisesRegex(qdfleet.ConfigError, "is external: it is evaluated by the programs that serve it"):
            self.run_sdk(None)
        with self.assertRaisesRegex(qdfleet.ConfigError, "unknown option --no-such-option"):
            self.run_sdk(sdk_tasks.sphere, no_such_option=1)
        with self.assertRaisesRegex(qdfleet.ConfigError, "name the task"):
            qdfleet.serve(sdk_tasks.sphere)

    def test_a_run_resumes_from_its_checkpoint(self):
        self.run_sdk(sdk_tasks.sphere, config=config(1500))
        whole = self.run_sdk(sdk_tasks.sphere, out=self.out + "w")
        resumed = self.run_sdk(sdk_tasks.sphere, config=None, resume=os.path.join(self.out, "checkpoint.pb"),
                               set=["budget { max_evaluations: 3000 }"], out=None)
        self.assertEqual(resumed["evaluations"], 3000)
        self.assertEqual(resumed["digest"], whole["digest"])


    def test_ctrl_c_stops_the_run_at_a_checkpoint_and_gives_python_its_handler_back(self):
        calls = []

        def interrupted(genotypes):  # SIGINT once the run's loop is well under way
            calls.append(len(genotypes))
            if len(calls) == 20:
                os.kill(os.getpid(), signal.SIGINT)
            return sdk_tasks.sphere(genotypes)

        with self.assertRaises(KeyboardInterrupt):
            self.run_sdk(interrupted, config=config(10_000_000), set=["scheduler { unit_size: 10 }"])
        stopped = qdfleet.read_checkpoint(os.path.join(self.out, "checkpoint.pb"))
        self.assertLess(stopped["evaluations"], 10_000_000)
        self.assertIs(signal.getsignal(signal.SIGINT), signal.default_int_handler)
        resumed = self.run_sdk(sdk_tasks.sphere, config=None, resume=os.path.join(self.out, "checkpoint.pb"),
                               set=[f"budget {{ max_evaluations: {stopped['evaluations'] + 1000} }}"], out=None)
        self.assertEqual(resumed["evaluations"], stopped["evaluations"] + 1000)


class Checkpoints(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.scratch = tempfile.TemporaryDirectory(prefix="qdfleet-test-")
        cls.out = os.path.join(cls.scratch.name, "out")
        cls.archive = qdfleet.run(config(), sdk_tasks.sphere, out=cls.out, quiet=True, no_plot=True)
        cls.path = os.path.join(cls.out, "checkpoint.pb")

    @classmethod
    def tearDownClass(cls):
        cls.scratch.cleanup()

    def test_a_frame_has_the_columns_of_qd_archive_export(self):
        frame = qdfleet.read_checkpoint(self.path, frame=True)
        self.assertEqual(list(frame.columns[:4]), ["cell", "fitness", "descriptor_0", "descriptor_1"])
        self.assertEqual(list(frame.columns[-1:]), ["genotype_5"])
        self.assertEqual(len(frame), self.archive["filled"])
        np.testing.assert_array_equal(frame["fitness"].to_numpy(), self.archive["fitness"])
        self.assertEqual(frame.attrs["digest"], self.archive["digest"])

    def test_the_digest_is_qd_archive_infos(self):
        info = subprocess.run([os.environ["QD_ARCHIVE"], "info", self.path], capture_output=True, text=True, check=True).stdout
        self.assertIn(f"digest: {self.archive['digest']}\n", info)
        self.assertIn(f"filled: {self.archive['filled']}\n", info)

    def test_a_damaged_checkpoint_is_a_config_error(self):
        damaged = os.path.join(self.scratch.name, "damaged.pb")
        with open(self.path, "rb") as f:
            data = bytearray(f.read())
        data[len(data) // 2] ^= 0xFF
        with open(damaged, "wb") as f:
            f.write(data)
        with self.assertRaisesRegex(qdfleet.ConfigError, "damaged.pb"):
            qdfleet.read_checkpoint(damaged)
        with self.assertRaisesRegex(qdfleet.ConfigError, "missing.pb"):
            qdfleet.read_checkpoint(os.path.join(self.scratch.name, "missing.pb"))


if __name__ == "__main__":
    unittest.main(argv=sys.argv)
