"""arith: the one numpy forward pass (float64, float32, int8) and the int8 rules."""
import numpy as np
import pytest

from lmm_train import arith, lmmfile, quantise, testmodel


def _torch_pair(activation, seed=0):
    torch = pytest.importorskip("torch")
    from lmm_train import nets
    torch.manual_seed(seed)
    mlp = nets.MLP([11, 17, 9, 5], activation)
    layers = [lmmfile.Dense(weight=lmmfile.Tensor(l.weight.detach().numpy().copy()),
                            bias=l.bias.detach().numpy().copy(),
                            activation=activation if i + 1 < len(mlp.layers) else "none")
              for i, l in enumerate(mlp.layers)]
    rng = np.random.default_rng(seed)
    net = lmmfile.Network(role="decompressor", layers=layers,
                          input_mean=rng.normal(size=11).astype(np.float32),
                          input_std=rng.uniform(0.5, 2, 11).astype(np.float32),
                          output_mean=rng.normal(size=5).astype(np.float32),
                          output_std=rng.uniform(0.5, 2, 5).astype(np.float32))
    return torch, mlp, net, rng.normal(size=(64, 11)).astype(np.float32)


@pytest.mark.parametrize("activation", ["relu", "elu"])
def test_float_modes_equal_torch(activation):
    torch, mlp, net, x = _torch_pair(activation)
    with torch.no_grad():
        xn = (torch.as_tensor(x) - torch.as_tensor(net.input_mean)) / torch.as_tensor(net.input_std)
        want32 = (mlp(xn) * torch.as_tensor(net.output_std) + torch.as_tensor(net.output_mean)).numpy()
        mlp64 = mlp.double()
        xn64 = (torch.as_tensor(x, dtype=torch.float64) - torch.as_tensor(net.input_mean, dtype=torch.float64)) / \
            torch.as_tensor(net.input_std, dtype=torch.float64)
        want64 = (mlp64(xn64) * torch.as_tensor(net.output_std, dtype=torch.float64)
                  + torch.as_tensor(net.output_mean, dtype=torch.float64)).numpy()
    got32 = arith.forward(net, x, "float32")
    got64 = arith.forward(net, x, "float64")
    assert got32.dtype == np.float32 and got64.dtype == np.float64
    np.testing.assert_allclose(got32, want32, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(got64, want64, rtol=1e-12, atol=1e-12)
    assert np.array_equal(arith.evaluate(net, x), got32)  # a float network runs in float32
    # in chunks (BLAS may sum a product of other shape in another order: float rounding apart)
    np.testing.assert_allclose(arith.forward(net, x, "float32", chunk=7), got32, rtol=1e-6, atol=1e-6)


def _reference_int8(net, row):
    """lib/format/reference.cpp's int8_network, one scalar float32 operation at a time."""
    f = np.float32
    v = [f(f(row[i]) - f(net.input_mean[i])) / f(net.input_std[i]) for i in range(len(row))]
    for d in net.layers:
        s_in = f(d.input_quant.scale)
        inv = f(1.0) / s_in
        q = [int(min(max(f(np.rint(f(x * inv))), f(d.input_quant.qmin)), f(d.input_quant.qmax))) for x in v]
        nxt = []
        for o in range(d.outputs):
            acc = sum(q[i] * int(d.weight.data[o, i]) for i in range(d.inputs))
            out = f(f(acc) * f(f(d.weight.scales[o]) * s_in)) + f(d.bias[o])
            if d.activation == "relu":
                out = out if out > f(0) else f(0)
            nxt.append(f(out))
        v = nxt
    return np.array([f(f(v[o] * f(net.output_std[o])) + f(net.output_mean[o])) for o in range(len(v))], np.float32)


def test_int8_mode_is_the_reference_arithmetic_bit_for_bit():
    m = testmodel.random_model(joints=2, z_size=3, hidden=(13, 7), seed=5)
    net = m.networks[0]
    rng = np.random.default_rng(6)
    calib = (net.input_mean + net.input_std * rng.normal(size=(500, net.inputs))).astype(np.float32)
    qnet = quantise.quantise_network(net, calib)
    x = (net.input_mean + net.input_std * rng.normal(size=(12, net.inputs))).astype(np.float32)
    x[:3] *= 50.0  # saturates at the clamps
    got = arith.forward(qnet, x, "int8")
    want = np.stack([_reference_int8(qnet, r) for r in x])
    assert np.array_equal(got.view(np.uint32), want.view(np.uint32))
    assert arith.runtime_mode(qnet) == "int8" and np.array_equal(arith.evaluate(qnet, x), got)
    # float32 mode runs the same int8 network on its dequantised weights, without quantised inputs
    assert not np.array_equal(arith.forward(qnet, x, "float32"), got)


def test_activation_quantisation_rounds_half_to_even_and_saturates():
    v = np.array([0.5, 1.5, 2.5, -0.5, -2.5, 1e9, -1e9, 0.26], np.float32)
    q = arith.quantise_activations(v, 1.0, -arith.INT8_MAX, arith.INT8_MAX)
    assert q.tolist() == [0, 2, 2, -0, -2, 127, -127, 0]
    assert arith.quantise_activations(np.array([-3.0], np.float32), 1.0, 0, arith.INT8_MAX).tolist() == [0]


def test_column_quantisation_round_trips_within_half_a_step():
    rng = np.random.default_rng(2)
    v = (rng.normal(size=(200, 5)) * [1, 10, 0.1, 3, 1]).astype(np.float32)
    v[:, 4] = -2.0
    for levels in (arith.INT8_MAX, arith.INT4_MAX):
        q, scale, offset = arith.quantise_columns(v, levels)
        assert np.abs(q).max() == levels
        back = arith.dequantise(q, scale, offset, "col")
        assert np.all(np.abs(back - v) <= scale / 2 + 1e-6)
        assert np.all(back[:, 4] == -2.0)


def test_int4_tensors_use_the_nibble_range():
    q = np.array([[arith.INT4_MIN, arith.INT4_MAX, 0]], np.int8)
    t = lmmfile.Tensor(q, "i4", scales=np.ones(3, np.float32), scale_axis="col")
    assert t.dequantised().tolist() == [[-8.0, 7.0, 0.0]]
    with pytest.raises(ValueError):
        lmmfile._pack_int4(np.array([[arith.INT4_MAX + 1]]))


def test_unknown_mode_is_refused():
    net = testmodel.random_model(joints=2, z_size=1, hidden=(4,)).networks[0]
    with pytest.raises(ValueError):
        arith.forward(net, np.zeros((1, net.inputs), np.float32), "float16")
